// A Transport decorator that injects the bus faults a real CAN controller reports, for
// tests of the master's reactions (test/faults/, docs/faults.md):
//   bus-off          send() returns kBusOff, stats().bus_off is true, one bus_off_event per
//                    entry (as SocketCAN reports CAN_ERR_BUSOFF); cleared = CAN_ERR_RESTARTED
//   send errors      send() returns kNoBufferSpace (ENOBUFS: the TX queue is full)
//   drop/duplicate   received frames lost or delivered twice, with a probability
//   garbage          arbitrary frames queued for receive() (injectReceive)
// Everything else is passed through to the wrapped transport, which must outlive this one.
// The controls are atomics: a test thread may flip them while the master runs.
#ifndef KIWI_CONTROLLER_CAN_FAULT_INJECTING_TRANSPORT_H
#define KIWI_CONTROLLER_CAN_FAULT_INJECTING_TRANSPORT_H

#include <atomic>
#include <deque>
#include <mutex>
#include <random>

#include "kiwi_controller/can/transport.h"

namespace kiwi_controller {
namespace can {

class FaultInjectingTransport : public Transport {
 public:
  explicit FaultInjectingTransport(Transport& inner, std::uint64_t seed = 1);

  void setBusOff(bool bus_off);
  void setSendErrors(bool failing) { send_errors_.store(failing); }
  /// Probabilities in [0, 1] for each received frame.
  void setReceiveDrop(double probability) { drop_probability_.store(probability); }
  void setReceiveDuplicate(double probability) { duplicate_probability_.store(probability); }
  /// Queues `frame` to be received before anything from the wrapped transport.
  void injectReceive(const kiwi_can_frame_t& frame);

  Status send(const kiwi_can_frame_t& frame) override;
  Status receive(kiwi_can_frame_t& out, std::chrono::microseconds timeout) override;
  int pollFd() const override { return inner_.pollFd(); }
  std::string describe() const override { return "fault-injecting(" + inner_.describe() + ")"; }
  /// The wrapped transport's counters, plus this layer's send errors and bus-off state.
  TransportStats stats() const override;

  std::uint64_t droppedFrames() const { return dropped_.load(); }
  std::uint64_t duplicatedFrames() const { return duplicated_.load(); }

 private:
  bool chance(double probability);

  Transport& inner_;
  std::atomic<bool> bus_off_{false}, send_errors_{false};
  std::atomic<double> drop_probability_{0.0}, duplicate_probability_{0.0};
  std::atomic<std::uint64_t> dropped_{0}, duplicated_{0}, injected_send_errors_{0}, bus_off_events_{0};
  std::mutex mutex_;  // rng and the injected / duplicate queue (receive side only)
  std::mt19937_64 rng_;
  std::deque<kiwi_can_frame_t> pending_;
};

}  // namespace can
}  // namespace kiwi_controller

#endif  // KIWI_CONTROLLER_CAN_FAULT_INJECTING_TRANSPORT_H
