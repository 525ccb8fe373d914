/* One amplifier (the firmware's own sources) behind a tiny C API for canopen_check.py (ctypes):
 * a HAL with a steady 24 V bus and a standing motor, frames sent by the firmware kept in a ring.
 * Host-only test harness (uses the heap); not part of the firmware. */
#include <stdlib.h>
#include <string.h>
#include "kiwi_servo/kiwi_servo.h"
typedef struct shim { kiwi_servo_t servo; kiwi_can_frame_t tx[256]; int head, tail; uint32_t now; } shim_t;
static void duty(void *u, float a, float b) { (void)u; (void)a; (void)b; }
static void bridge(void *u, bool e) { (void)u; (void)e; }
static float cur(void *u) { (void)u; return 0.0f; }
static float bus(void *u) { (void)u; return 24.0f; }
static bool enc(void *u, uint32_t *c) { (void)u; *c = 0; return true; }
static bool txf(void *u, const kiwi_can_frame_t *f) { shim_t *s = u; s->tx[s->tail++ % 256] = *f; return true; }
static void fl(void *u, bool a) { (void)u; (void)a; }
static uint32_t nowf(void *u) { return ((shim_t *)u)->now; }
shim_t *shim_new(uint8_t node) {
  shim_t *s = calloc(1, sizeof *s);
  kiwi_servo_config_t c; kiwi_servo_hal_t h = {s, duty, bridge, cur, bus, enc, txf, fl, nowf};
  kiwi_servo_default_config(&c, node);
  c.heartbeat_period_ms = 0;
  c.rpdo_timeout_ms = 0;
  if (kiwi_servo_init(&s->servo, &c, &h) != KIWI_SERVO_OK) return NULL;
  return s;
}
void shim_send(shim_t *s, uint32_t id, uint8_t dlc, const uint8_t *d) {
  kiwi_can_frame_t f; memset(&f, 0, sizeof f); f.id = id; f.dlc = dlc; memcpy(f.data, d, dlc > 8 ? 8 : dlc);
  kiwi_servo_on_can_frame(&s->servo, &f);
}
void shim_tick(shim_t *s, int n) { for (int i = 0; i < n; ++i) { s->now += 1000; kiwi_servo_control_tick(&s->servo); } }
int shim_pop(shim_t *s, uint32_t *id, uint8_t *dlc, uint8_t *d) {
  if (s->head == s->tail) return 0;
  kiwi_can_frame_t *f = &s->tx[s->head++ % 256]; *id = f->id; *dlc = f->dlc; memcpy(d, f->data, 8); return 1;
}
uint8_t shim_state(shim_t *s) { return (uint8_t)kiwi_servo_drive_state(&s->servo); }
