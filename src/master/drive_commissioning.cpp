#include "kiwi_controller/master/drive_commissioning.hpp"
#include "kiwi_controller/common/format_number.hpp"

#include <chrono>
#include <cmath>
#include <cstdio>

namespace kiwi_controller {
namespace master {

namespace {

constexpr std::uint16_t kCia402Profile = 402;  // 0x1000 bits 0..15 of a drive (CiA 402)
constexpr std::uint32_t kEventDriven = 255;     // RPDO transmission type: act on arrival (CiA 301)

std::string hex32(std::uint32_t v) {
  char text[16];
  std::snprintf(text, sizeof text, "0x%08X", unsigned(v));
  return text;
}

std::string nodeName(std::uint8_t node_id) { return "node " + std::to_string(node_id); }

}  // namespace

std::string validate(const CommissioningConfig& c, std::size_t wheels, double heartbeat_timeout_s) {
  if (c.heartbeat_period_ms < 10 || c.heartbeat_period_ms > 5000)
    return "drive_heartbeat_period_ms: must be within 10..5000 ms (got " + std::to_string(c.heartbeat_period_ms) + ")";
  if (heartbeat_timeout_s * 1000.0 < 2.0 * c.heartbeat_period_ms)
    return "drive_heartbeat_period_ms: " + std::to_string(c.heartbeat_period_ms) +
           " ms leaves less than two heartbeats within heartbeat_timeout_s (" + formatNumber(heartbeat_timeout_s) + " s)";
  if (!c.expected.empty() && c.expected.size() != wheels)
    return "drive_vendor_ids, drive_product_codes: one entry per wheel (" + std::to_string(wheels) + ")";
  for (std::size_t i = 0; i < c.expected.size(); ++i) {
    const std::int64_t fields[2] = {c.expected[i].vendor_id, c.expected[i].product_code};
    const char* names[2] = {"drive_vendor_ids", "drive_product_codes"};
    for (int k = 0; k < 2; ++k)
      if (fields[k] < -1 || fields[k] > 0xFFFFFFFFll)
        return std::string(names[k]) + "[" + std::to_string(i) + "]: must be -1 (not checked) or a 32-bit value (got " +
               std::to_string(fields[k]) + ")";
  }
  if (!(c.sdo_timeout_s >= 0.01 && c.sdo_timeout_s <= 10.0))
    return "drive_sdo_timeout_s: must be within 0.01..10 s (got " + formatNumber(c.sdo_timeout_s) + ")";
  if (!(c.boot_timeout_s >= c.sdo_timeout_s && c.boot_timeout_s <= 600.0))
    return "drive_boot_timeout_s: must be within drive_sdo_timeout_s..600 s (got " + formatNumber(c.boot_timeout_s) + ")";
  return {};
}

DriveCommissioner::DriveCommissioner(const MasterConfig& master, const CommissioningConfig& config)
    : master_(master), config_(config), sdo_(config.sdo_timeout_s), identities_(master.node_ids.size()) {
  if (!master_.node_ids.empty()) buildSteps(master_.node_ids[0]);
}

void DriveCommissioner::buildSteps(std::uint8_t node) {
  steps_ = {
      {Op::kUpload, 0x1000, 0, false},  // device type
      {Op::kUpload, 0x1018, 1, false},  // vendor id (mandatory)
      {Op::kUpload, 0x1018, 2, true},   // product code
      {Op::kUpload, 0x1018, 3, true},   // revision
      {Op::kUpload, 0x1018, 4, true},   // serial
      {Op::kUpload, 0x1008, 0, true},   // device name
  };
  auto add = [this](Op op, std::uint16_t index, std::uint8_t sub, std::uint32_t value, std::uint8_t size,
                    bool optional = false) { steps_.push_back({op, index, sub, optional, value, size}); };
  // The force budget's torques are per mille of the drive's rated torque (CiA 402).
  if (config_.force_budget) add(Op::kUpload, 0x6076, 0, 0, 4);
  add(Op::kDownload, 0x1017, 0, config_.heartbeat_period_ms, 2);  // heartbeat period
  const std::uint32_t divider = static_cast<std::uint32_t>(master_.tpdo2_sync_divider);
  if (master_.profile == DriveProfile::kKiwi) {
    // TPDO2's transmission type is written in Pre-operational (CiA 301), then the PDO
    // communication objects the master's frames rely on are read: the kiwi defaults or refuse.
    add(Op::kPreOperational, 0, 0, 0, 0);
    add(Op::kCheck, 0x1400, 1, KIWI_CO_COB_RPDO1 + node, 4);
    add(Op::kCheck, 0x1400, 2, kEventDriven, 1);
    if (config_.force_budget) {
      add(Op::kCheck, 0x1402, 1, KIWI_CO_COB_RPDO3 + node, 4);
      add(Op::kCheck, 0x1402, 2, kEventDriven, 1);
    }
    add(Op::kCheck, 0x1800, 1, KIWI_CO_COB_TPDO1 + node, 4);
    add(Op::kCheck, 0x1800, 2, 1, 1);  // TPDO1 on every SYNC: the limiter's feedback
    add(Op::kCheck, 0x1801, 1, KIWI_CO_COB_TPDO2 + node, 4);
    add(Op::kDownload, 0x1801, 2, divider, 1);
    add(Op::kCheck, 0x1801, 2, divider, 1);
    // Read the mapping objects the master's frames rely on: the kiwi default or refuse.
    auto check = [&add](std::uint16_t index, std::initializer_list<std::uint32_t> entries) {
      add(Op::kCheck, index, 0, static_cast<std::uint32_t>(entries.size()), 1);
      std::uint8_t sub = 1;
      for (std::uint32_t e : entries) add(Op::kCheck, index, sub++, e, 4);
    };
    check(0x1600, {KIWI_CO_MAP_RPDO1_1, KIWI_CO_MAP_RPDO1_2, KIWI_CO_MAP_RPDO1_3});
    if (config_.force_budget) check(0x1602, {KIWI_CO_MAP_RPDO3_1, KIWI_CO_MAP_RPDO3_2, KIWI_CO_MAP_RPDO3_3});
    check(0x1A00, {KIWI_CO_MAP_TPDO1_1, KIWI_CO_MAP_TPDO1_2, KIWI_CO_MAP_TPDO1_3});
    check(0x1A01, {KIWI_CO_MAP_TPDO2_1, KIWI_CO_MAP_TPDO2_2, KIWI_CO_MAP_TPDO2_3, KIWI_CO_MAP_TPDO2_4});
    return;
  }
  // cia402: the standard layout, mapped in Pre-operational by CiA 301's procedure.
  constexpr std::uint32_t kNotValid = 0x80000000u;
  add(Op::kPreOperational, 0, 0, 0, 0);
  add(Op::kModes, 0x6502, 0, 0, 4);
  auto map = [&add, node](std::uint16_t comm, std::uint32_t cob, int transmission,
                          std::initializer_list<std::uint32_t> entries) {
    const std::uint16_t mapping = static_cast<std::uint16_t>(comm + 0x200);
    add(Op::kDownload, comm, 1, kNotValid | (cob + node), 4);
    if (transmission >= 0) add(Op::kDownload, comm, 2, static_cast<std::uint32_t>(transmission), 1);
    add(Op::kDownload, mapping, 0, 0, 1);
    std::uint8_t sub = 1;
    for (std::uint32_t e : entries) add(Op::kDownload, mapping, sub++, e, 4);
    add(Op::kDownload, mapping, 0, static_cast<std::uint32_t>(entries.size()), 1);
    add(Op::kDownload, comm, 1, cob + node, 4);
  };
  auto disable = [&add, node](std::uint16_t comm, std::uint32_t cob) {
    add(Op::kDownload, comm, 1, kNotValid | (cob + node), 4, true);  // absent PDO: fine
  };
  map(0x1400, KIWI_CO_COB_RPDO1, -1, {KIWI_CO_MAP_ENTRY(0x6040, 0, 16), KIWI_CO_MAP_ENTRY(0x60FF, 0, 32)});
  if (config_.force_budget)
    map(0x1401, KIWI_CO_COB_RPDO2, -1,
        {KIWI_CO_MAP_ENTRY(0x60B2, 0, 16), KIWI_CO_MAP_ENTRY(0x60E0, 0, 16), KIWI_CO_MAP_ENTRY(0x60E1, 0, 16)});
  else
    disable(0x1401, KIWI_CO_COB_RPDO2);
  disable(0x1402, KIWI_CO_COB_RPDO3);
  disable(0x1403, 0x500u);  // RPDO4
  map(0x1800, KIWI_CO_COB_TPDO1, 1, {KIWI_CO_MAP_ENTRY(0x6041, 0, 16), KIWI_CO_MAP_ENTRY(0x606C, 0, 32)});
  map(0x1801, KIWI_CO_COB_TPDO2, static_cast<int>(divider), {KIWI_CO_MAP_ENTRY(0x6064, 0, 32)});
  disable(0x1802, 0x380u);  // TPDO3
  disable(0x1803, 0x480u);  // TPDO4
  add(Op::kDownload, 0x6060, 0, KIWI_CO_MODE_CSV, 1);
}

void DriveCommissioner::restart() {
  // Runs in the control loop (CanMaster): nothing here allocates once built.
  sdo_.cancel();
  for (DriveIdentity& id : identities_) {
    DriveIdentity blank;
    blank.device_name.swap(id.device_name);  // keeps the name's storage
    blank.device_name.clear();
    id = std::move(blank);
  }
  wheel_ = 0;
  step_ = 0;
  started_ = false;
  finished_ = false;
  start_s_ = -1.0;
  error_.clear();
  nmt_pending_ = false;
  if (!master_.node_ids.empty()) buildSteps(master_.node_ids[0]);
}

void DriveCommissioner::fail(const std::string& line) {
  error_ = line;
  finished_ = true;
}

void DriveCommissioner::startStep(double now_s) {
  const StepSpec& s = steps_[step_];
  const std::uint8_t node = master_.node_ids[wheel_];
  if (s.op == Op::kPreOperational) {
    kiwi_co_nmt_encode(&nmt_frame_, KIWI_CO_NMT_ENTER_PRE_OPERATIONAL, node);
    nmt_pending_ = true;
    ++step_;
    return;
  }
  if (s.op == Op::kDownload) sdo_.startDownloadU32(node, s.index, s.subindex, s.value, s.size, now_s);
  else sdo_.startUpload(node, s.index, s.subindex, now_s);
  started_ = true;
}

void DriveCommissioner::finishStep(double now_s) {
  const StepSpec& s = steps_[step_];
  const std::uint8_t node = master_.node_ids[wheel_];
  DriveIdentity& id = identities_[wheel_];
  started_ = false;
  if (sdo_.state() == SdoState::kTimedOut) {
    // A drive still booting answers nothing: ask again until the boot timeout.
    if (step_ == 0 && now_s - start_s_ < config_.boot_timeout_s) return;
    fail(step_ == 0 ? nodeName(node) + ": no SDO answer within drive_boot_timeout_s " + formatNumber(config_.boot_timeout_s) +
                          " s (is it powered, at this node id, with an SDO server?)"
                    : sdo_.describe());
    return;
  }
  if (sdo_.state() == SdoState::kAborted) {
    if (s.optional && (sdo_.abortCode() == KIWI_SDO_ABORT_NO_OBJECT || sdo_.abortCode() == KIWI_SDO_ABORT_NO_SUBINDEX)) {
      ++step_;
      return;
    }
    std::string line = sdo_.describe();
    if (s.op == Op::kDownload && s.index == 0x1801 && s.subindex == 2)
      line += ": the drive refuses TPDO2 transmission type " + std::to_string(s.value) + " (feedback_tpdo2_divider)";
    fail(line);
    return;
  }
  const std::uint32_t v = sdo_.valueU32();
  const bool communication = (s.index >= 0x1400 && s.index < 0x1600) || (s.index >= 0x1800 && s.index < 0x1A00);
  if (s.op == Op::kCheck && communication) {
    // a PDO's COB-ID (sub 1) or transmission type (sub 2)
    if (v != s.value) {
      char at[16];
      std::snprintf(at, sizeof at, "0x%04X:%02X", unsigned(s.index), unsigned(s.subindex));
      const bool cob = s.subindex == 1;
      fail(nodeName(node) + ": PDO communication " + at + (cob ? " (COB-ID) = " + hex32(v) : " (transmission type) = " + std::to_string(v)) +
           ", drive_profile kiwi needs " + (cob ? hex32(s.value) : std::to_string(s.value)));
      return;
    }
  } else if (s.op == Op::kCheck) {
    if (v != s.value) {
      char at[16];
      std::snprintf(at, sizeof at, "0x%04X:%02X", unsigned(s.index), unsigned(s.subindex));
      fail(nodeName(node) + ": PDO mapping " + at + " = " + hex32(v) + ", the kiwi default is " + hex32(s.value) +
           " (drive_profile kiwi needs the default mapping; drive_profile cia402 maps the standard objects)");
      return;
    }
  } else if (s.op == Op::kModes) {
    id.supported_modes = v;
    if (!(v & (1u << 8))) {
      fail(nodeName(node) + ": supported drive modes 0x6502 = " + hex32(v) +
           " has no cyclic synchronous velocity (bit 8), which drive_profile cia402 needs");
      return;
    }
  } else if (s.index == 0x1000) {
    id.device_type = v;
    if ((v & 0xFFFFu) != kCia402Profile) {
      fail(nodeName(node) + ": device type 0x1000 = " + hex32(v) + " is not a CiA 402 drive (low 16 bits 0x0192 expected)");
      return;
    }
  } else if (s.index == 0x1018) {
    (s.subindex == 1 ? id.vendor_id : s.subindex == 2 ? id.product_code : s.subindex == 3 ? id.revision : id.serial) = v;
    const ExpectedIdentity* e = config_.expected.empty() ? nullptr : &config_.expected[wheel_];
    const std::int64_t want = !e ? -1 : s.subindex == 1 ? e->vendor_id : s.subindex == 2 ? e->product_code : -1;
    if (want >= 0 && std::uint32_t(want) != v) {
      fail(nodeName(node) + ": identity 0x1018:0" + std::to_string(s.subindex) + " (" +
           (s.subindex == 1 ? "vendor id" : "product code") + ") = " + hex32(v) + (e->from_start_up ? ", at start-up " : ", configured ") +
           hex32(std::uint32_t(want)));
      return;
    }
  } else if (s.index == 0x1008) {
    id.device_name.assign(sdo_.data().begin(), sdo_.data().end());
    while (!id.device_name.empty() && id.device_name.back() == '\0') id.device_name.pop_back();
  } else if (s.index == 0x6076) {
    id.rated_torque_mNm = v;
    const ExpectedIdentity* e = config_.expected.empty() ? nullptr : &config_.expected[wheel_];
    if (v == 0) {
      fail(nodeName(node) + ": rated torque 0x6076 = 0: the force budget's torques are per mille of it "
                            "(set the drive's rated torque, or force_limits false)");
      return;
    }
    if (e && e->rated_torque_mNm >= 0 && std::uint32_t(e->rated_torque_mNm) != v) {
      fail(nodeName(node) + ": rated torque 0x6076 = " + std::to_string(v) + " mN m, at start-up " +
           std::to_string(e->rated_torque_mNm) + " mN m (the master's torque scaling was made with it)");
      return;
    }
  } else if (s.index == 0x1017) {
    id.heartbeat_period_ms = config_.heartbeat_period_ms;
    id.identified = true;
  }
  if (++step_ >= steps_.size()) id.pdos_configured = true;
}

void DriveCommissioner::step(double now_s) {
  if (finished_) return;
  if (start_s_ < 0) start_s_ = now_s;
  sdo_.onTime(now_s);
  if (started_ && !sdo_.busy()) finishStep(now_s);
  if (finished_) return;
  if (step_ >= steps_.size()) {
    step_ = 0;
    if (++wheel_ >= wheelCount()) {
      finished_ = true;
      return;
    }
    buildSteps(master_.node_ids[wheel_]);
  }
  if (!started_ && !sdo_.hasPendingFrame()) startStep(now_s);  // a timeout's abort goes out first
}

std::string runCommissioning(DriveCommissioner& c, can::Transport& transport, const std::function<double()>& now_s) {
  kiwi_can_frame_t frame;
  while (!c.finished()) {
    c.step(now_s());
    while (c.nextFrame(frame)) transport.send(frame);
    if (transport.receive(frame, std::chrono::milliseconds(5)) == can::Status::kOk) c.onFrame(frame, now_s());
  }
  while (c.nextFrame(frame)) transport.send(frame);
  return c.error();
}

std::string describeIdentity(std::uint8_t node_id, const DriveIdentity& id) {
  return nodeName(node_id) + ": " + (id.device_name.empty() ? "(no device name)" : id.device_name) + ", device type " +
         hex32(id.device_type) + ", vendor " + hex32(id.vendor_id) + " product " + hex32(id.product_code) +
         " revision " + hex32(id.revision) + " serial " + hex32(id.serial) + ", heartbeat " +
         std::to_string(id.heartbeat_period_ms) + " ms" + (id.supported_modes ? ", modes 0x6502 " + hex32(id.supported_modes) : "");
}

std::vector<std::string> adoptRatedTorques(const std::vector<DriveIdentity>& identities, MasterConfig& master) {
  std::vector<std::string> lines;
  for (std::size_t i = 0; i < identities.size() && i < master.scaling.size(); ++i) {
    if (identities[i].rated_torque_mNm == 0) continue;
    const double drive_Nm = identities[i].rated_torque_mNm * 1e-3;
    double& configured_Nm = master.scaling[i].rated_torque_Nm;
    if (std::fabs(drive_Nm - configured_Nm) > 1e-3 * configured_Nm)
      lines.push_back("wheel " + std::to_string(i + 1) + " (" + nodeName(master.node_ids[i]) + "): rated torque 0x6076 = " +
                      formatNumber(drive_Nm) + " N m, the robot's motor gives " + formatNumber(configured_Nm) +
                      " N m: the force budget is scaled with the drive's");
    configured_Nm = drive_Nm;
  }
  return lines;
}

}  // namespace master
}  // namespace kiwi_controller
