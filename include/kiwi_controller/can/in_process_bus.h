// InProcessBus: any number of connected endpoints in one process, with the same semantics
// as the UDP bus (every other endpoint receives, the sender does not). For simulations and
// tests that run the master and the amplifiers in one process. Carries classical and CAN FD
// frames (an endpoint's receive() hands out classical ones only, receiveFd() both).
//
// With a bitrate (InProcessBusTiming) the bus has the UDP bus's wire model (wire_model.h)
// on its own clock, which its users step (simulated time): send() offers the frame to the
// wire at the clock's current time; advanceTo(t) moves the clock to t, commits the
// arbitrations up to t and hands every frame whose last bit has left the wire by t to its
// receivers' queues, in wire order. Nothing is delivered between advanceTo() calls, and
// receive() never waits for the wire: a frame not yet through is simply not there yet.
#ifndef KIWI_CONTROLLER_CAN_IN_PROCESS_BUS_H
#define KIWI_CONTROLLER_CAN_IN_PROCESS_BUS_H

#include <cstddef>
#include <cstdint>
#include <memory>

#include "kiwi_controller/can/transport.h"

namespace kiwi_controller {
namespace can {

struct InProcessBusTiming {
  double bitrate_bps = 0.0;       // 0: no wire model, send() delivers at once
  double data_bitrate_bps = 0.0;  // CAN FD data phase of BRS frames; 0: bitrate_bps
  bool worst_case_stuffing = true;
};

// What the wire carried, for tests that measure bus load on simulated time.
struct InProcessBusLoad {
  uint64_t frames_delivered = 0;       // frames through the wire (with a bitrate)
  int64_t busy_ns = 0;                 // their wire time, summed
  uint64_t wire_overflow_dropped = 0;  // offers refused: WireBus::kCapacity frames queued
  int64_t now_ns = 0;                  // the bus's clock
};

class InProcessBus {
 public:
  static constexpr std::size_t kQueueCapacity = 256;  // frames per endpoint

  InProcessBus();
  explicit InProcessBus(const InProcessBusTiming& timing);
  ~InProcessBus();
  InProcessBus(const InProcessBus&) = delete;
  InProcessBus& operator=(const InProcessBus&) = delete;

  // A new endpoint on this bus. Endpoints may outlive the bus object (they keep
  // the shared state alive); a destroyed endpoint leaves the bus.
  std::unique_ptr<Transport> connect();

  // The bus's clock (ns, starts at 0). A time before the clock's is ignored. Without a
  // bitrate it only moves the clock.
  void advanceTo(int64_t now_ns);
  int64_t nowNs() const;
  // The next time advanceTo() changes something: the first scheduled frame's wire end, else
  // the next arbitration; INT64_MAX when the wire is idle or there is no bitrate.
  int64_t nextWireEventNs() const;
  InProcessBusLoad load() const;

  struct State;

 private:
  std::shared_ptr<State> state_;
};

}  // namespace can
}  // namespace kiwi_controller

#endif  // KIWI_CONTROLLER_CAN_IN_PROCESS_BUS_H
