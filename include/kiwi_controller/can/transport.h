// CAN transport interface shared by the node and its tests.
//
// One abstract Transport carries kiwi_can_frame_t (the struct the firmware uses)
// over SocketCAN, over a UDP-multicast bus on loopback (for kernels without CAN),
// or over in-process test doubles. Everything here is ROS-free C++17.
//
// send()/receive() never throw and never allocate for the real transports
// (SocketCanTransport, UdpBusTransport, InProcessBus endpoints); failures are
// reported as Status and counted in TransportStats.
#ifndef KIWI_CONTROLLER_CAN_TRANSPORT_H
#define KIWI_CONTROLLER_CAN_TRANSPORT_H

#include <atomic>
#include <chrono>
#include <cstdint>
#include <memory>
#include <string>

#include "kiwi_controller/can/can_fd_frame.h"
#include "kiwi_protocol/can_frame.h"

namespace kiwi_controller {
namespace can {

enum class Status {
  kOk,            // frame sent / frame received into `out`
  kTimeout,       // receive(): nothing arrived within a positive timeout
  kWouldBlock,    // receive() with timeout 0 found nothing; send(): socket buffer full (EAGAIN)
  kNoBufferSpace, // send(): the interface's transmit queue is full (ENOBUFS); retry later
  kBusOff,        // send() failed while the controller reports bus-off
  kError,         // any other OS / transport error (errno kept in stats().last_errno)
  kInvalidFrame,  // send(): the frame fails validateFrame(); nothing was sent
  kNotSupported,  // sendFd(): an FD frame on a transport (or interface) without CAN FD
};

const char* toString(Status status);

// TransportStats' uint64_t counters, one X(name) each: Transport::Counters and its snapshot
// follow from the same list.
#define KIWI_CAN_TRANSPORT_COUNTERS(X)                                                              \
  X(frames_sent)                                                                                    \
  X(frames_received)                                                                                \
  X(invalid_frames_rejected)  /* send() refused before reaching the wire */                         \
  X(send_errors)              /* send() returned anything but kOk / kInvalidFrame */                \
  X(send_no_buffer)           /* subset of send_errors: the transmit queue was full (ENOBUFS) */    \
  X(send_would_block)         /* subset of send_errors: the socket buffer was full (EAGAIN) */      \
  X(receive_errors)           /* OS errors while reading */                                         \
  X(malformed_dropped)        /* reads that did not decode to a valid frame */                      \
  X(receive_overflow_dropped) /* frames lost because our receive queue was full */                  \
  X(error_frames_received)    /* frames with KIWI_CAN_FLAG_ERROR */                                 \
  X(bus_off_events)           /* entries into bus-off (CAN_ERR_BUSOFF error frames) */              \
  X(fd_frames_skipped)        /* FD frames that arrived at receive() (classical): not handed out */

// Counters since the transport was opened, as every transport can mean them (counters
// only one implementation has are its own: UdpBusTransport::udpStats()). Copied out by
// value, so reading them never races with the sending / receiving threads.
struct TransportStats {
#define KIWI_CAN_STATS_FIELD(name) uint64_t name = 0;
  KIWI_CAN_TRANSPORT_COUNTERS(KIWI_CAN_STATS_FIELD)
#undef KIWI_CAN_STATS_FIELD
  bool bus_off = false;  // bus-off seen and no CAN_ERR_RESTARTED since
  int last_errno = 0;    // errno of the most recent kError
};

// Returns kOk, or kInvalidFrame when: dlc > 8; unknown flag bits; an extended
// (or error) frame id above 29 bits; a standard frame id above 11 bits; the
// error flag combined with EXTENDED or RTR.
// Error frames carry the error class bits in `id` (as Linux's CAN_ERR_MASK does).
Status validateFrame(const kiwi_can_frame_t& frame);

// Builds a frame; `data` may be null when dlc is 0. dlc above 8 is kept as given
// so callers can construct invalid frames on purpose (validateFrame rejects them).
kiwi_can_frame_t makeFrame(uint32_t id, uint8_t flags, uint8_t dlc, const uint8_t* data = nullptr);

bool framesEqual(const kiwi_can_frame_t& a, const kiwi_can_frame_t& b);  // compares data[0..dlc) only

// "0x123 [3] 01 02 03", "0x12345678 EXT RTR [0]" — for logs and test messages.
std::string formatFrame(const kiwi_can_frame_t& frame);

class Transport {
 public:
  virtual ~Transport();

  // Non-blocking: queues one frame or returns why not.
  virtual Status send(const kiwi_can_frame_t& frame) = 0;

  // Waits up to `timeout` for one frame. timeout == 0 polls once (kWouldBlock if
  // nothing is there); a negative timeout waits without limit.
  virtual Status receive(kiwi_can_frame_t& out, std::chrono::microseconds timeout) = 0;

  // Batches, for a control cycle's frames: sendBatch() sends frames[0..count) in order as
  // that many send() calls would, each frame's status in statuses[i], and returns how many
  // went out (kOk); a transport may put them on the wire with one system call.
  // receiveBatch() hands out up to `capacity` frames that are already there (timeout 0) and
  // stops at the first receive() that is not kOk; it returns how many. The defaults call
  // send() / receive() frame by frame.
  virtual int sendBatch(const kiwi_can_frame_t* frames, int count, Status* statuses);
  virtual int receiveBatch(kiwi_can_frame_t* out, int capacity);
  // A file descriptor that polls readable (POLLIN) while receive() may have a frame;
  // for callers that multiplex several sources. -1 if there is none.
  virtual int pollFd() const = 0;

  // "socketcan:vcan0", "udp://239.255.0.1:30000 (sender 0x...)", ...
  virtual std::string describe() const = 0;

  virtual TransportStats stats() const;

  // CAN FD. A transport that carries FD frames overrides all four; the defaults are a
  // classical transport's. On an FD transport receive() hands out classical frames only
  // (an FD frame is counted in stats().fd_frames_skipped), as a SocketCAN socket without
  // CAN_RAW_FD_FRAMES; receiveFd() hands out both kinds.
  //
  // sendFd(): a classical frame (no kFdFlagFd) goes out as send() would send it; an FD frame
  // that fails fdFrameProblem() is kInvalidFrame; a valid one on a transport without FD is
  // kNotSupported (fdUnavailableReason() says why in one line). Non-blocking like send().
  virtual Status sendFd(const CanFdFrame& frame);
  // Like receive(), for either kind of frame.
  virtual Status receiveFd(CanFdFrame& out, std::chrono::microseconds timeout);
  virtual bool carriesFd() const { return false; }
  // Empty when carriesFd(); else "<describe()>: <why no CAN FD>".
  virtual std::string fdUnavailableReason() const;

 protected:
  // Lock-free counters updated from send/receive; stats() snapshots them.
  struct Counters {
#define KIWI_CAN_COUNTER_FIELD(name) std::atomic<uint64_t> name{0};
    KIWI_CAN_TRANSPORT_COUNTERS(KIWI_CAN_COUNTER_FIELD)
#undef KIWI_CAN_COUNTER_FIELD
    std::atomic<bool> bus_off{false};
    std::atomic<int> last_errno{0};
  };

  static void bump(std::atomic<uint64_t>& counter) { counter.fetch_add(1, std::memory_order_relaxed); }
  // Counts a failed send and returns the status that describes `errno_value`.
  Status countSendErrno(int errno_value);
  // errno_value 0: counts a frame sent, kOk; else countSendErrno(errno_value).
  Status sentOrError(int errno_value) {
    if (errno_value != 0) return countSendErrno(errno_value);
    bump(counters_.frames_sent);
    return Status::kOk;
  }
  // Counts a failed receive (errno_value kept for stats()) and returns kError.
  Status countReceiveErrno(int errno_value);
  TransportStats snapshotCounters() const;
  // sendFd()'s last step: puts a valid FD frame on the wire, called only while carriesFd().
  // The default is a classical transport's: kNotSupported.
  virtual Status sendFdFrame(const CanFdFrame& frame);

  Counters counters_;
};

// A transport that reads both kinds of frame on one path, receiveAny(): receive() is it with
// accept_fd false, narrowed to the classical frame; receiveFd() with accept_fd true.
class SharedReceiveTransport : public Transport {
 public:
  Status receive(kiwi_can_frame_t& out, std::chrono::microseconds timeout) override;
  Status receiveFd(CanFdFrame& out, std::chrono::microseconds timeout) override;

 protected:
  // accept_fd false: an FD frame is counted (fd_frames_skipped), not handed out.
  virtual Status receiveAny(CanFdFrame& out, std::chrono::microseconds timeout, bool accept_fd) = 0;
};

// Opens the transport named by the `can_interface` parameter:
//   "udp://239.X.Y.Z:PORT"  userspace bus over loopback multicast (UdpBusTransport);
//                           "...?bitrate=N" gives it a wire of N bit/s (can/wire_model.h)
//                           "...?bitrate=N&dbitrate=D" and a CAN FD data phase of D bit/s
//   anything else           a SocketCAN interface name such as "can0" or "vcan0"
// Returns nullptr and a one-line reason in *error (if error is not null) on failure.
// require_fd: an interface that cannot carry CAN FD frames is refused (one line naming it).
std::unique_ptr<Transport> openTransport(const std::string& can_interface, std::string* error,
                                         bool require_fd = false);

}  // namespace can
}  // namespace kiwi_controller

#endif  // KIWI_CONTROLLER_CAN_TRANSPORT_H
