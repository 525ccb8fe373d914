// libFuzzer target: the master's SDO response handling (src/master/sdo_client.cpp and the
// start-up commissioning over it, drive_commissioning.cpp). Arbitrary frames arrive as the
// servers' responses during an upload, a segmented download and a whole commissioning run
// (kiwi and cia402 drive profiles). Checked beyond crashes and sanitizer reports: the client
// only ever sends SDO requests to the node it talks to (0x600 + n, DLC 8), the cia402
// commissioning also NMT "enter Pre-operational" to one of its nodes; an upload never holds more than its bound; a finished
// commissioning is either ok or has one error line; a finished transfer sends no more frames
// until the next one starts.
#include "kiwi_controller/master/drive_commissioning.hpp"
#include "kiwi_controller/master/sdo_client.hpp"

#include <cstdint>
#include <cstdlib>
#include <cstring>

using namespace kiwi_controller::master;

namespace {

void require(bool condition) {
  if (!condition) std::abort();
}

// Frames from the input: 11 bytes each (id selector, dlc, 8 data bytes, time step).
struct Reader {
  const std::uint8_t* data;
  std::size_t size;
  std::size_t at = 0;
  bool next(std::uint8_t node, kiwi_can_frame_t& f, double& dt_s) {
    if (at + 11 > size) return false;
    const std::uint8_t* p = data + at;
    at += 11;
    // Mostly the right server's response id, sometimes another node's or anything.
    f = kiwi_can_frame_t{};
    f.id = p[0] < 200 ? 0x580u + node : p[0] < 230 ? 0x580u + (p[0] & 0x7F) : 0x500u + p[0];
    f.flags = p[0] == 255 ? 1 : 0;
    f.dlc = p[1] % 10 == 9 ? 8 : p[1] % 9;
    std::memcpy(f.data, p + 2, 8);
    dt_s = p[10] * 0.004;  // up to ~1 s: time-outs happen too
    return true;
  }
};

void checkSent(SdoClient& client, std::uint8_t node) {
  kiwi_can_frame_t out;
  while (client.nextFrame(out)) {
    require(out.id == 0x600u + node);
    require(out.dlc == 8);
    require(out.flags == 0);
  }
}

void fuzzTransfer(const std::uint8_t* data, std::size_t size, bool upload) {
  const std::uint8_t node = 1 + (size ? data[0] % 127 : 0);
  SdoClient client(0.5);
  double t = 0.0;
  std::uint8_t payload[40];
  for (std::size_t i = 0; i < sizeof payload; ++i) payload[i] = std::uint8_t(i * 7);
  const std::size_t length = size > 1 ? data[1] % sizeof payload : 4;
  if (upload) client.startUpload(node, 0x1008, 0, t);
  else client.startDownload(node, 0x2000, 1, payload, length, t);
  checkSent(client, node);
  Reader in{data, size, 2};
  kiwi_can_frame_t f;
  double dt = 0.0;
  while (in.next(node, f, dt)) {
    const bool was_busy = client.busy();
    client.onFrame(f, t);
    t += dt;
    client.onTime(t);
    require(client.data().size() <= 4096 + 7);
    if (!was_busy) {  // nothing moves once a transfer has ended
      kiwi_can_frame_t out;
      require(!client.nextFrame(out));
    }
    checkSent(client, node);
    if (client.state() == SdoState::kDone && !upload) require(client.data().size() == length);
  }
}

void fuzzCommissioning(const std::uint8_t* data, std::size_t size, DriveProfile profile) {
  MasterConfig master;
  master.profile = profile;
  CommissioningConfig config;
  config.force_budget = (data[0] & 0x10) != 0;
  config.boot_timeout_s = 2.0;
  config.expected = {{-1, -1}, {0x4B495749, -1}, {-1, 0x402}};
  DriveCommissioner c(master, config);
  double t = 0.0;
  Reader in{data, size, 1};
  kiwi_can_frame_t f;
  double dt = 0.0;
  // The node being asked is the one whose request went out last.
  std::uint8_t node = 1;
  for (int i = 0; i < 10000 && !c.finished(); ++i) {
    c.step(t);
    kiwi_can_frame_t out;
    while (c.nextFrame(out)) {
      // cia402: an NMT "enter Pre-operational" for one of our nodes before its mapping
      if (profile == DriveProfile::kCia402 && out.id == 0x000u) {
        require(out.dlc == 2 && out.data[0] == 0x80 && out.data[1] >= 1 && out.data[1] <= 3);
        continue;
      }
      require(out.id >= 0x601u && out.id <= 0x603u && out.dlc == 8);
      node = std::uint8_t(out.id - 0x600u);
    }
    if (!in.next(node, f, dt)) break;
    c.onFrame(f, t);
    t += dt;
  }
  if (c.finished()) require(c.ok() != !c.error().empty());
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  switch (data[0] % 4) {
    case 0: fuzzTransfer(data, size, true); break;
    case 1: fuzzTransfer(data, size, false); break;
    case 2: fuzzCommissioning(data, size, DriveProfile::kKiwi); break;
    default: fuzzCommissioning(data, size, DriveProfile::kCia402); break;
  }
  return 0;
}
