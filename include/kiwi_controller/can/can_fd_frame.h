// A CAN frame that may be a CAN FD frame (ISO 11898-1:2015: FDF format, up to 64 data bytes,
// the BRS and ESI bits), for the node's transports. The firmware and its protocol header stay
// classical: kiwi_can_frame_t is unchanged, and a CanFdFrame without kFdFlagFd is exactly a
// kiwi_can_frame_t (toFdFrame / toClassicFrame convert without loss). Like Linux's can_frame
// and canfd_frame: the first fields mean the same, the data array is longer.
#ifndef KIWI_CONTROLLER_CAN_CAN_FD_FRAME_H
#define KIWI_CONTROLLER_CAN_CAN_FD_FRAME_H

#include <cstdint>
#include <string>

#include "kiwi_protocol/can_frame.h"

namespace kiwi_controller {
namespace can {

constexpr uint8_t kCanFdMaxLength = 64;

// Flag bits next to KIWI_CAN_FLAG_EXTENDED / RTR / ERROR (bits 0..2) in CanFdFrame::flags
// and in the userspace bus's FD datagram.
constexpr uint8_t kFdFlagFd = 1u << 3;   // an FD frame (FDF recessive); no remote frames in FD
constexpr uint8_t kFdFlagBrs = 1u << 4;  // bit rate switch: the data phase at the data bitrate
constexpr uint8_t kFdFlagEsi = 1u << 5;  // error state indicator: the sender is error passive

struct CanFdFrame {
  uint32_t id = 0;     // 11-bit or 29-bit identifier, without flag bits
  uint8_t length = 0;  // data bytes: 0..8 classical; 0..8, 12, 16, 20, 24, 32, 48, 64 FD
  uint8_t flags = 0;   // KIWI_CAN_FLAG_* | kFdFlag*
  uint8_t data[kCanFdMaxLength] = {};
};

// The 16 FD lengths by DLC code: 0..8, 12, 16, 20, 24, 32, 48, 64.
bool isValidFdLength(int length);
// DLC code 0..15 of a valid FD length, -1 otherwise.
int fdDlcOfLength(int length);
// Length of DLC code 0..15, -1 otherwise.
int fdLengthOfDlc(int dlc);

// Empty string for a frame every transport may carry, else one line naming the problem:
// classical (no kFdFlagFd): the rules of validateFrame() and no BRS / ESI;
// FD: a valid FD length, no RTR (FD has no remote frames), no ERROR, id within 11 / 29 bits.
std::string fdFrameProblem(const CanFdFrame& frame);
// fdFrameProblem(frame).empty(), without building the line (no allocation).
bool isValidFdFrame(const CanFdFrame& frame);

// length above 64 is kept as given (clipped data) so callers can build invalid frames on purpose.
CanFdFrame makeFdFrame(uint32_t id, uint8_t flags, uint8_t length, const uint8_t* data = nullptr);
CanFdFrame toFdFrame(const kiwi_can_frame_t& frame);
// False (and *out untouched) for an FD frame: it does not fit a classical frame.
bool toClassicFrame(const CanFdFrame& frame, kiwi_can_frame_t* out);
bool fdFramesEqual(const CanFdFrame& a, const CanFdFrame& b);  // data[0..length) only
// "0x123 FD BRS [12] 00 01 ...", a classical frame as formatFrame() writes it.
std::string formatFdFrame(const CanFdFrame& frame);

}  // namespace can
}  // namespace kiwi_controller

#endif  // KIWI_CONTROLLER_CAN_CAN_FD_FRAME_H
