#include "kiwi_controller/testing/fault_injecting_transport.h"

namespace kiwi_controller {
namespace can {

FaultInjectingTransport::FaultInjectingTransport(Transport& inner, std::uint64_t seed) : inner_(inner), rng_(seed) {}

void FaultInjectingTransport::setBusOff(bool bus_off) {
  if (bus_off && !bus_off_.exchange(true)) bus_off_events_.fetch_add(1);
  if (!bus_off) bus_off_.store(false);
}

void FaultInjectingTransport::injectReceive(const kiwi_can_frame_t& frame) {
  std::lock_guard<std::mutex> lock(mutex_);
  pending_.push_back(frame);
}

bool FaultInjectingTransport::chance(double probability) {
  return probability > 0.0 && std::uniform_real_distribution<double>(0.0, 1.0)(rng_) < probability;
}

Status FaultInjectingTransport::send(const kiwi_can_frame_t& frame) {
  if (bus_off_.load()) {
    injected_send_errors_.fetch_add(1);
    return Status::kBusOff;
  }
  if (send_errors_.load()) {
    injected_send_errors_.fetch_add(1);
    return Status::kNoBufferSpace;
  }
  return inner_.send(frame);
}

Status FaultInjectingTransport::receive(kiwi_can_frame_t& out, std::chrono::microseconds timeout) {
  std::lock_guard<std::mutex> lock(mutex_);
  for (;;) {
    if (!pending_.empty()) {
      out = pending_.front();
      pending_.pop_front();
      return Status::kOk;
    }
    const Status s = inner_.receive(out, timeout);
    if (s != Status::kOk) return s;
    if (chance(drop_probability_.load())) {
      dropped_.fetch_add(1);
      continue;
    }
    if (chance(duplicate_probability_.load())) {
      duplicated_.fetch_add(1);
      pending_.push_back(out);
    }
    return Status::kOk;
  }
}

TransportStats FaultInjectingTransport::stats() const {
  TransportStats s = inner_.stats();
  s.send_errors += injected_send_errors_.load();
  s.bus_off_events += bus_off_events_.load();
  s.bus_off = s.bus_off || bus_off_.load();
  return s;
}

}  // namespace can
}  // namespace kiwi_controller
