/* One CAN frame as both the amplifier firmware and the ROS node see it.
 * Plain C99, no dependencies: the firmware HAL, the node's transports and the
 * simulator all pass this struct, so a frame means the same thing everywhere. */
#ifndef KIWI_PROTOCOL_CAN_FRAME_H
#define KIWI_PROTOCOL_CAN_FRAME_H

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

enum {
  KIWI_CAN_MAX_DLC = 8,
  KIWI_CAN_SFF_MASK = 0x7FFu,      /* 11-bit standard identifier */
  KIWI_CAN_EFF_MASK = 0x1FFFFFFFu  /* 29-bit extended identifier */
};

/* Bits of kiwi_can_frame_t.flags (same meaning as Linux's CAN_EFF/RTR/ERR flags). */
enum {
  KIWI_CAN_FLAG_EXTENDED = 1u << 0, /* id is 29-bit */
  KIWI_CAN_FLAG_RTR = 1u << 1,      /* remote transmission request, no data */
  KIWI_CAN_FLAG_ERROR = 1u << 2     /* error frame reported by the controller */
};

typedef struct kiwi_can_frame {
  uint32_t id;    /* 11-bit or 29-bit identifier, without flag bits */
  uint8_t dlc;    /* 0..8 data bytes */
  uint8_t flags;  /* KIWI_CAN_FLAG_* */
  uint8_t data[KIWI_CAN_MAX_DLC];
} kiwi_can_frame_t;

#ifdef __cplusplus
}
#endif

#endif /* KIWI_PROTOCOL_CAN_FRAME_H */
