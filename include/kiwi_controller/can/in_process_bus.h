// InProcessBus: any number of connected endpoints in one process, with the same semantics
// as the UDP bus (every other endpoint receives, the sender does not). For simulations and
// tests that run the master and the amplifiers in one process.
#ifndef KIWI_CONTROLLER_CAN_IN_PROCESS_BUS_H
#define KIWI_CONTROLLER_CAN_IN_PROCESS_BUS_H

#include <cstddef>
#include <memory>

#include "kiwi_controller/can/transport.h"

namespace kiwi_controller {
namespace can {

class InProcessBus {
 public:
  static constexpr std::size_t kQueueCapacity = 256;  // frames per endpoint

  InProcessBus();
  ~InProcessBus();
  InProcessBus(const InProcessBus&) = delete;
  InProcessBus& operator=(const InProcessBus&) = delete;

  // A new endpoint on this bus. Endpoints may outlive the bus object (they keep
  // the shared state alive); a destroyed endpoint leaves the bus.
  std::unique_ptr<Transport> connect();

  struct State;

 private:
  std::shared_ptr<State> state_;
};

}  // namespace can
}  // namespace kiwi_controller

#endif  // KIWI_CONTROLLER_CAN_IN_PROCESS_BUS_H
