// CANopen SDO client (CiA 301 §7.2.4), ROS-free and non-blocking: one transfer at a time,
// expedited and segmented upload and download, with the frames of kiwi_sdo.h (the codec the
// amplifiers' server uses). The caller owns the transport and the clock: it sends what
// nextFrame() gives, feeds every received frame to onFrame() and calls onTime(); so the same
// client runs in lockstep tests and, through runSdoTransfer(), on a real bus before the
// control loop starts. Inside the loop it is only ever stepped (CanMaster's re-commissioning of a
// restarted drive), never waited on.
#pragma once

#include "kiwi_controller/can/transport.h"
#include "kiwi_protocol/kiwi_sdo.h"

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

namespace kiwi_controller {
namespace master {

enum class SdoState : std::uint8_t {
  kIdle,      ///< nothing started
  kBusy,      ///< waiting for the server
  kDone,      ///< finished; data() holds an upload's bytes
  kAborted,   ///< the server (or this client, on a protocol error) aborted: abortCode()
  kTimedOut,  ///< no answer within the timeout; an abort was sent to the server
};
const char* toString(SdoState state);

class SdoClient {
 public:
  /// `timeout_s`: the longest wait for each response (CiA 301 leaves it to the application).
  explicit SdoClient(double timeout_s = 0.5);

  void startUpload(std::uint8_t node_id, std::uint16_t index, std::uint8_t subindex, double now_s);
  /// `size` bytes; up to 4 go expedited, longer values segmented.
  void startDownload(std::uint8_t node_id, std::uint16_t index, std::uint8_t subindex, const std::uint8_t* data,
                     std::size_t size, double now_s);
  void startDownloadU32(std::uint8_t node_id, std::uint16_t index, std::uint8_t subindex, std::uint32_t value,
                        std::size_t size, double now_s);

  /// The next frame to send (a request, a segment, or an abort), if any.
  bool nextFrame(kiwi_can_frame_t& out);
  bool hasPendingFrame() const { return have_frame_; }
  /// A received frame; true when it was this transfer's server's response (consumed).
  bool onFrame(const kiwi_can_frame_t& frame, double now_s);
  /// Ends a transfer whose server has not answered within the timeout.
  void onTime(double now_s);
  /// Forgets the transfer in progress and any frame not yet sent, without an abort (the
  /// server restarted). Keeps the buffer's storage.
  void cancel();

  SdoState state() const { return state_; }
  bool busy() const { return state_ == SdoState::kBusy; }
  std::uint32_t abortCode() const { return abort_code_; }
  /// An upload's bytes (valid in kDone).
  const std::vector<std::uint8_t>& data() const { return data_; }
  /// The upload's bytes as a little-endian unsigned number (the first 4).
  std::uint32_t valueU32() const;
  /// "node 2 0x1018:01: abort 0x06020000 (object does not exist ...)" or "… no answer in 0.5 s".
  std::string describe() const;

 private:
  void begin(std::uint8_t node_id, std::uint16_t index, std::uint8_t subindex, double now_s);
  void queue(const kiwi_can_frame_t& frame);
  void abortTransfer(std::uint32_t code);
  void queueNextDownloadSegment();

  double timeout_s_;
  SdoState state_ = SdoState::kIdle;
  bool uploading_ = false;
  std::uint8_t node_id_ = 0;
  std::uint16_t index_ = 0;
  std::uint8_t subindex_ = 0;
  std::uint8_t toggle_ = 0;
  std::uint32_t abort_code_ = 0;
  double deadline_s_ = 0.0;
  std::uint32_t expected_size_ = 0;  ///< segmented upload's indicated size, 0 = not indicated
  std::vector<std::uint8_t> data_;   ///< upload: received; download: to send
  std::size_t sent_ = 0;             ///< download: bytes sent in segments
  bool in_segments_ = false;         ///< the initiate is answered, segments follow
  bool have_frame_ = false;
  kiwi_can_frame_t frame_{};
};

/// One transfer over a live transport, blocking until it ends (start-up only, never in the
/// control loop). Frames that are not the response go to `other` (may be empty).
SdoState runSdoTransfer(SdoClient& client, can::Transport& transport, const std::function<double()>& now_s,
                        const std::function<void(const kiwi_can_frame_t&)>& other);

}  // namespace master
}  // namespace kiwi_controller
