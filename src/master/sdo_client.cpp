#include "kiwi_controller/master/sdo_client.hpp"

#include <chrono>
#include <cstdio>

namespace kiwi_controller {
namespace master {

const char* toString(SdoState state) {
  switch (state) {
    case SdoState::kIdle: return "idle";
    case SdoState::kBusy: return "busy";
    case SdoState::kDone: return "done";
    case SdoState::kAborted: return "aborted";
    case SdoState::kTimedOut: return "timed out";
  }
  return "?";
}

SdoClient::SdoClient(double timeout_s) : timeout_s_(timeout_s) { data_.reserve(64); }

void SdoClient::cancel() {
  state_ = SdoState::kIdle;
  have_frame_ = false;
  in_segments_ = false;
  data_.clear();
}

void SdoClient::begin(std::uint8_t node_id, std::uint16_t index, std::uint8_t subindex, double now_s) {
  node_id_ = node_id;
  index_ = index;
  subindex_ = subindex;
  toggle_ = 0;
  abort_code_ = 0;
  expected_size_ = 0;
  sent_ = 0;
  in_segments_ = false;
  data_.clear();
  have_frame_ = false;
  deadline_s_ = now_s + timeout_s_;
  state_ = SdoState::kBusy;
}

void SdoClient::queue(const kiwi_can_frame_t& frame) {
  frame_ = frame;
  have_frame_ = true;
}

void SdoClient::startUpload(std::uint8_t node_id, std::uint16_t index, std::uint8_t subindex, double now_s) {
  begin(node_id, index, subindex, now_s);
  uploading_ = true;
  kiwi_can_frame_t f;
  if (kiwi_sdo_encode_upload_initiate(&f, node_id, index, subindex) != KIWI_CO_OK) {
    state_ = SdoState::kAborted;
    abort_code_ = KIWI_SDO_ABORT_GENERAL;
    return;
  }
  queue(f);
}

void SdoClient::startDownload(std::uint8_t node_id, std::uint16_t index, std::uint8_t subindex,
                              const std::uint8_t* data, std::size_t size, double now_s) {
  begin(node_id, index, subindex, now_s);
  uploading_ = false;
  data_.assign(data, data + size);
  kiwi_can_frame_t f;
  const int rc = size <= KIWI_SDO_EXPEDITED_MAX
                     ? kiwi_sdo_encode_download_expedited(&f, node_id, index, subindex, data, std::uint8_t(size))
                     : kiwi_sdo_encode_download_initiate(&f, node_id, index, subindex, std::uint32_t(size));
  if (rc != KIWI_CO_OK) {
    state_ = SdoState::kAborted;
    abort_code_ = KIWI_SDO_ABORT_GENERAL;
    return;
  }
  queue(f);
}

void SdoClient::startDownloadU32(std::uint8_t node_id, std::uint16_t index, std::uint8_t subindex,
                                 std::uint32_t value, std::size_t size, double now_s) {
  std::uint8_t bytes[4];
  for (int i = 0; i < 4; ++i) bytes[i] = std::uint8_t(value >> (8 * i));
  startDownload(node_id, index, subindex, bytes, size > 4 ? 4 : size, now_s);
}

bool SdoClient::nextFrame(kiwi_can_frame_t& out) {
  if (!have_frame_) return false;
  out = frame_;
  have_frame_ = false;
  return true;
}

void SdoClient::abortTransfer(std::uint32_t code) {
  kiwi_can_frame_t f;
  if (kiwi_sdo_encode_abort(&f, KIWI_SDO_COB_REQUEST, node_id_, index_, subindex_, code) == KIWI_CO_OK) queue(f);
  abort_code_ = code;
  state_ = SdoState::kAborted;
}

void SdoClient::queueNextDownloadSegment() {
  const std::size_t left = data_.size() - sent_;
  const std::uint8_t len = std::uint8_t(left > std::size_t(KIWI_SDO_SEGMENT_MAX) ? std::size_t(KIWI_SDO_SEGMENT_MAX) : left);
  const std::uint8_t last = sent_ + len == data_.size() ? 1 : 0;
  kiwi_can_frame_t f;
  kiwi_sdo_encode_download_segment(&f, node_id_, toggle_, data_.data() + sent_, len, last);
  sent_ += len;
  in_segments_ = true;
  queue(f);
}

bool SdoClient::onFrame(const kiwi_can_frame_t& frame, double now_s) {
  if (state_ != SdoState::kBusy || frame.id != std::uint32_t(KIWI_SDO_COB_RESPONSE) + node_id_) return false;
  kiwi_sdo_msg_t m;
  if (kiwi_sdo_decode_response(&frame, node_id_, &m) != KIWI_CO_OK) {
    abortTransfer(KIWI_SDO_ABORT_COMMAND);
    return true;
  }
  deadline_s_ = now_s + timeout_s_;
  if (m.kind == KIWI_SDO_ABORT) {
    abort_code_ = m.abort_code;
    state_ = SdoState::kAborted;
    return true;
  }
  const bool initiate = m.kind == KIWI_SDO_RESP_UPLOAD_INITIATE || m.kind == KIWI_SDO_RESP_DOWNLOAD_INITIATE;
  if (initiate && (m.index != index_ || m.subindex != subindex_)) {
    abortTransfer(KIWI_SDO_ABORT_GENERAL);  // an answer about another object
    return true;
  }
  if (uploading_ && m.kind == KIWI_SDO_RESP_UPLOAD_INITIATE && !in_segments_) {
    if (m.expedited) {
      data_.assign(m.data, m.data + m.len);
      state_ = SdoState::kDone;
      return true;
    }
    expected_size_ = m.size_indicated ? m.size : 0;
    kiwi_can_frame_t f;
    kiwi_sdo_encode_upload_segment_request(&f, node_id_, toggle_);
    queue(f);
    in_segments_ = true;
    return true;
  }
  if (uploading_ && m.kind == KIWI_SDO_RESP_UPLOAD_SEGMENT && in_segments_) {
    if (m.toggle != toggle_) {
      abortTransfer(KIWI_SDO_ABORT_TOGGLE);
      return true;
    }
    data_.insert(data_.end(), m.data, m.data + m.len);
    if (m.last) {
      if (expected_size_ != 0 && data_.size() != expected_size_) abortTransfer(KIWI_SDO_ABORT_LENGTH);
      else state_ = SdoState::kDone;
      return true;
    }
    if (data_.size() > 4096) {  // longer than any object here: a server that never ends
      abortTransfer(KIWI_SDO_ABORT_LENGTH_HIGH);
      return true;
    }
    toggle_ ^= 1u;
    kiwi_can_frame_t f;
    kiwi_sdo_encode_upload_segment_request(&f, node_id_, toggle_);
    queue(f);
    return true;
  }
  if (!uploading_ && m.kind == KIWI_SDO_RESP_DOWNLOAD_INITIATE && !in_segments_) {
    if (data_.size() <= KIWI_SDO_EXPEDITED_MAX) state_ = SdoState::kDone;
    else queueNextDownloadSegment();
    return true;
  }
  if (!uploading_ && m.kind == KIWI_SDO_RESP_DOWNLOAD_SEGMENT && in_segments_) {
    if (m.toggle != toggle_) {
      abortTransfer(KIWI_SDO_ABORT_TOGGLE);
      return true;
    }
    if (sent_ == data_.size()) {
      state_ = SdoState::kDone;
      return true;
    }
    toggle_ ^= 1u;
    queueNextDownloadSegment();
    return true;
  }
  abortTransfer(KIWI_SDO_ABORT_COMMAND);  // a response that does not fit this transfer
  return true;
}

void SdoClient::onTime(double now_s) {
  if (state_ == SdoState::kBusy && now_s > deadline_s_) {
    abortTransfer(KIWI_SDO_ABORT_TIMEOUT);
    state_ = SdoState::kTimedOut;
  }
}

std::uint32_t SdoClient::valueU32() const {
  std::uint32_t v = 0;
  for (std::size_t i = 0; i < data_.size() && i < 4; ++i) v |= std::uint32_t(data_[i]) << (8 * i);
  return v;
}

std::string SdoClient::describe() const {
  char text[200];
  const int n = std::snprintf(text, sizeof text, "node %u 0x%04X:%02X: ", unsigned(node_id_), unsigned(index_),
                              unsigned(subindex_));
  switch (state_) {
    case SdoState::kAborted:
      std::snprintf(text + n, sizeof text - n, "abort 0x%08X (%s)", unsigned(abort_code_),
                    kiwi_sdo_abort_text(abort_code_));
      break;
    case SdoState::kTimedOut:
      std::snprintf(text + n, sizeof text - n, "no SDO answer within %g s", timeout_s_);
      break;
    default:
      std::snprintf(text + n, sizeof text - n, "%s", toString(state_));
  }
  return text;
}

SdoState runSdoTransfer(SdoClient& client, can::Transport& transport, const std::function<double()>& now_s,
                        const std::function<void(const kiwi_can_frame_t&)>& other) {
  kiwi_can_frame_t frame;
  while (true) {
    while (client.nextFrame(frame)) transport.send(frame);
    if (!client.busy()) break;
    if (transport.receive(frame, std::chrono::milliseconds(5)) == can::Status::kOk) {
      if (!client.onFrame(frame, now_s()) && other) other(frame);
    }
    client.onTime(now_s());
  }
  while (client.nextFrame(frame)) transport.send(frame);  // a timeout's abort
  return client.state();
}

}  // namespace master
}  // namespace kiwi_controller
