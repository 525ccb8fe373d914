#include "kiwi_controller/can/can_fd_frame.h"

#include <algorithm>
#include <cstdio>
#include <cstring>

namespace kiwi_controller {
namespace can {

namespace {
constexpr uint8_t kFdLengths[16] = {0, 1, 2, 3, 4, 5, 6, 7, 8, 12, 16, 20, 24, 32, 48, 64};
constexpr uint8_t kClassicFlags = KIWI_CAN_FLAG_EXTENDED | KIWI_CAN_FLAG_RTR | KIWI_CAN_FLAG_ERROR;
constexpr uint8_t kAllFlags = kClassicFlags | kFdFlagFd | kFdFlagBrs | kFdFlagEsi;

std::string frameName(const CanFdFrame& frame) {
  char name[48];
  std::snprintf(name, sizeof(name), "%s frame 0x%X", (frame.flags & kFdFlagFd) ? "CAN FD" : "CAN",
                static_cast<unsigned>(frame.id));
  return name;
}
}  // namespace

int fdDlcOfLength(int length) {
  for (int dlc = 0; dlc < 16; ++dlc)
    if (kFdLengths[dlc] == length) return dlc;
  return -1;
}

int fdLengthOfDlc(int dlc) { return dlc >= 0 && dlc < 16 ? kFdLengths[dlc] : -1; }

bool isValidFdLength(int length) { return fdDlcOfLength(length) >= 0; }

namespace {

enum class Fault { kNone, kUnknownFlags, kBrsEsiOnClassical, kClassicalTooLong, kErrorWithOthers, kFdRemote,
                   kFdError, kFdLength, kIdAbove29, kIdAbove11 };

// No allocation: send() and the datagram decoder call it for every frame.
Fault fdFrameFault(const CanFdFrame& frame) {
  if (frame.flags & ~kAllFlags) return Fault::kUnknownFlags;
  if (!(frame.flags & kFdFlagFd)) {
    if (frame.flags & (kFdFlagBrs | kFdFlagEsi)) return Fault::kBrsEsiOnClassical;
    if (frame.length > KIWI_CAN_MAX_DLC) return Fault::kClassicalTooLong;
    if ((frame.flags & KIWI_CAN_FLAG_ERROR) && (frame.flags & ~KIWI_CAN_FLAG_ERROR)) return Fault::kErrorWithOthers;
  } else {
    if (frame.flags & KIWI_CAN_FLAG_RTR) return Fault::kFdRemote;
    if (frame.flags & KIWI_CAN_FLAG_ERROR) return Fault::kFdError;
    if (!isValidFdLength(frame.length)) return Fault::kFdLength;
  }
  const bool wide_id = (frame.flags & (KIWI_CAN_FLAG_EXTENDED | KIWI_CAN_FLAG_ERROR)) != 0;
  if ((frame.id & ~(wide_id ? KIWI_CAN_EFF_MASK : KIWI_CAN_SFF_MASK)) != 0)
    return wide_id ? Fault::kIdAbove29 : Fault::kIdAbove11;
  return Fault::kNone;
}

}  // namespace

bool isValidFdFrame(const CanFdFrame& frame) { return fdFrameFault(frame) == Fault::kNone; }

std::string fdFrameProblem(const CanFdFrame& frame) {
  const Fault fault = fdFrameFault(frame);
  if (fault == Fault::kNone) return {};
  const std::string name = frameName(frame);
  switch (fault) {
    case Fault::kUnknownFlags: {
      char bits[8];
      std::snprintf(bits, sizeof(bits), "0x%02X", static_cast<unsigned>(frame.flags & ~kAllFlags));
      return name + ": unknown flag bits " + bits;
    }
    case Fault::kBrsEsiOnClassical: return name + ": BRS / ESI only exist on CAN FD frames";
    case Fault::kClassicalTooLong:
      return name + ": length " + std::to_string(frame.length) + " is above 8 (a classical frame; set the FD flag)";
    case Fault::kErrorWithOthers: return name + ": an error frame carries no EXT / RTR";
    case Fault::kFdRemote: return name + ": CAN FD has no remote frames (RTR)";
    case Fault::kFdError: return name + ": an error frame is not an FD frame";
    case Fault::kFdLength:
      return name + ": length " + std::to_string(frame.length) +
             " is not a CAN FD length (0..8, 12, 16, 20, 24, 32, 48, 64)";
    case Fault::kIdAbove29: return name + ": id above 29 bits";
    case Fault::kIdAbove11: return name + ": id above 11 bits (a standard frame)";
    case Fault::kNone: break;
  }
  return {};
}

CanFdFrame makeFdFrame(uint32_t id, uint8_t flags, uint8_t length, const uint8_t* data) {
  CanFdFrame frame;
  frame.id = id;
  frame.flags = flags;
  frame.length = length;
  if (data != nullptr) std::memcpy(frame.data, data, std::min<std::size_t>(length, kCanFdMaxLength));
  return frame;
}

CanFdFrame toFdFrame(const kiwi_can_frame_t& frame) {
  CanFdFrame out;
  out.id = frame.id;
  out.flags = frame.flags;
  out.length = frame.dlc;
  std::memcpy(out.data, frame.data, std::min<std::size_t>(frame.dlc, KIWI_CAN_MAX_DLC));
  return out;
}

bool toClassicFrame(const CanFdFrame& frame, kiwi_can_frame_t* out) {
  if (frame.flags & (kFdFlagFd | kFdFlagBrs | kFdFlagEsi)) return false;
  kiwi_can_frame_t classic{};
  classic.id = frame.id;
  classic.flags = frame.flags;
  classic.dlc = frame.length;
  std::memcpy(classic.data, frame.data, std::min<std::size_t>(frame.length, KIWI_CAN_MAX_DLC));
  *out = classic;
  return true;
}

bool fdFramesEqual(const CanFdFrame& a, const CanFdFrame& b) {
  if (a.id != b.id || a.flags != b.flags || a.length != b.length) return false;
  return std::memcmp(a.data, b.data, std::min<std::size_t>(a.length, kCanFdMaxLength)) == 0;
}

std::string formatFdFrame(const CanFdFrame& frame) {
  std::string out;
  char head[64];
  std::snprintf(head, sizeof(head), "0x%X%s%s%s%s%s%s [%u]", static_cast<unsigned>(frame.id),
                (frame.flags & KIWI_CAN_FLAG_EXTENDED) ? " EXT" : "", (frame.flags & KIWI_CAN_FLAG_RTR) ? " RTR" : "",
                (frame.flags & KIWI_CAN_FLAG_ERROR) ? " ERR" : "", (frame.flags & kFdFlagFd) ? " FD" : "",
                (frame.flags & kFdFlagBrs) ? " BRS" : "", (frame.flags & kFdFlagEsi) ? " ESI" : "",
                static_cast<unsigned>(frame.length));
  out = head;
  const std::size_t length = std::min<std::size_t>(frame.length, kCanFdMaxLength);
  for (std::size_t i = 0; i < length; ++i) {
    char byte[4];
    std::snprintf(byte, sizeof(byte), " %02X", frame.data[i]);
    out += byte;
  }
  return out;
}

}  // namespace can
}  // namespace kiwi_controller
