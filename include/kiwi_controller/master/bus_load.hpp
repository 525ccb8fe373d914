// CAN bus load of a master configuration (ROS-free; docs/can_protocol.md, "Bus load").
//
// A classical CAN bus carries at most its bitrate, and a control cycle's frames must fit in
// a fraction of it: the rest is for heartbeats, EMCYs, SDOs and the jitter of arbitration.
// The userspace bus has no bitrate unless its interface asks for one (`?bitrate=`), so a
// configuration that cannot exist on a real bus could run there unnoticed; the node
// computes the load at start-up and refuses what cannot fit.
#pragma once

#include <string>
#include <vector>

namespace kiwi_controller {
namespace master {

/// Bits one CAN 2.0A (11-bit identifier) data frame occupies on the wire, the 3-bit
/// interframe space included: 47 + 8n without stuff bits; with the worst case of bit
/// stuffing (one stuff bit per 4 bits of the 34 + 8n stuffed bits, Davis et al., "Controller
/// Area Network (CAN) schedulability analysis", Real-Time Systems 35, 2007, eq. 1) 47 + 8n +
/// ⌊(33 + 8n) / 4⌋. n = 0..8 data bytes. The formula lives in kiwi_can (can/wire_model.h,
/// which the userspace bus's bitrate model uses too); this is its standard-frame case.
int classicFrameBits(int data_bytes, bool worst_case_stuffing);

/// One CAN FD frame (11-bit identifier, bit-rate switch on, n = 0..16 data bytes) in bits at
/// the nominal bitrate, the data phase counted at `data_ratio` = data bitrate / nominal
/// bitrate (> 0). ISO 11898-1:2015 field by field: 33 nominal-rate bits (SOF, identifier,
/// RRS, IDE, FDF, res, BRS, 4 worst-case dynamic stuff bits among them; ACK slot and
/// delimiter, EOF, 3-bit interframe space) + 33 + 8n + ⌊(4 + 8n)/4⌋ data-rate bits (ESI, DLC,
/// data with worst-case dynamic stuffing, stuff count, 17-bit CRC, 6 fixed stuff bits, CRC
/// delimiter); without stuffing the 4 + ⌊(4 + 8n)/4⌋ dynamic stuff bits are left out (the
/// fixed ones stay). For n <= 8 the worst case is can::fdFrameBits's (the wire model's).
double fdFrameBits(int data_bytes, double data_ratio, bool worst_case_stuffing);

/// Which objects the cyclic PDOs carry (docs/can_protocol.md).
enum class DriveProfile {
  kKiwi,    ///< the in-tree amplifier's default mapping (today's frames)
  kCia402,  ///< standard CiA 402 objects only, mapped by SDO at boot
};
const char* toString(DriveProfile profile);
/// "kiwi" or "cia402" → profile; false for anything else.
bool parseDriveProfile(const std::string& text, DriveProfile& out);

/// What puts frames on the bus.
struct BusTrafficConfig {
  DriveProfile profile = DriveProfile::kKiwi;
  int drives = 3;
  double control_rate_hz = 100.0;   ///< RPDOs and SYNC per second
  bool force_budget = true;         ///< a torque-budget RPDO per drive each cycle
  bool sync_counter = false;        ///< SYNC with a counter byte
  /// TPDO2 (kiwi: currents, voltage, fault bits; cia402: position) on every n-th SYNC:
  /// n / divider frames per cycle on average (the node's default is 10, MasterConfig).
  int status_pdo_sync_divider = 1;
  double heartbeat_period_s = 0.1;  ///< each drive's heartbeat; 0 = none
  /// 0: classical CAN; > 0: every frame (heartbeats included) is a CAN FD frame with bit-rate
  /// switch, the data phase at this multiple of the bitrate (fdFrameBits): the node's can_fd
  /// (the transport's FdFramingTransport), or planning.
  double fd_data_ratio = 0.0;
};

/// One kind of frame: its data length and how many go out per second (all drives).
struct FrameKind {
  std::string name;
  int data_bytes = 0;
  double per_second = 0.0;
};

struct BusLoad {
  std::vector<FrameKind> frames;
  double frames_per_s = 0.0;
  double bits_per_cycle_nominal = 0.0;  ///< the cyclic frames of one control cycle, no stuff bits
  double bits_per_cycle_worst = 0.0;    ///< the same with worst-case stuffing
  double bits_per_s_worst = 0.0;        ///< everything, worst case
  double load_nominal = 0.0;            ///< fraction of the bitrate, no stuff bits
  double load_worst = 0.0;              ///< fraction of the bitrate, worst-case stuffing
  /// The highest control rate whose worst-case load stays within the limit [Hz].
  double max_control_rate_hz = 0.0;
};

/// The frames of `config` on a bus of `bitrate_bps`; the limit is a fraction (0, 1].
BusLoad computeBusLoad(const BusTrafficConfig& config, double bitrate_bps, double load_limit);

/// Empty when the worst-case load is within the limit, else one line naming rate, bitrate
/// and load ("control_rate_hz 1000 Hz on a 1000 kbit/s bus: worst-case load 124.0 % exceeds
/// can_bus_load_limit 80 % (at most 645 Hz fit)").
std::string checkBusLoad(const BusTrafficConfig& config, double bitrate_bps, double load_limit);

/// One line for the start-up log: frames per cycle, bits, load, the highest rate that fits.
std::string describeBusLoad(const BusTrafficConfig& config, double bitrate_bps, double load_limit);

/// The highest control rate within `load_limit` for 125, 250, 500 and 1000 kbit/s, for both
/// profiles with and without the force budget, and with the force budget and TPDO2 at every
/// 10th SYNC (the node's default): a markdown table (docs/can_protocol.md; `kiwi_bus_load --table`).
std::string busLoadTableMarkdown(double load_limit);

}  // namespace master
}  // namespace kiwi_controller
