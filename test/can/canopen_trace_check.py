#!/usr/bin/env python3
"""Checks a candump -L log of the master and the amplifiers against CiA 301 / CiA 402.

Usage: canopen_trace_check.py LOG --junit FILE [--nodes 1,2,3] [--sync-period-ms 10]
           [--heartbeat-ms 50] [--master-output FILE] [--master-rc N]

The decoder is written from the CiA 301 frame definitions (COB-IDs, NMT, SYNC, heartbeat,
EMCY, SDO command specifiers, dynamic PDO mapping) and CiA 402 (controlword, statusword),
with the standard library only: it does not import the package's codec, so a bug shared by
the master and the firmware (both use kiwi_canopen.h / kiwi_sdo.h) shows up here. The PDOs
are decoded through the mapping the log's SDO downloads wrote. One JUnit test case per
check; exit 0 when all passed (test/can/bus_trace_test.sh, docs/building_and_testing.md).
"""
import argparse
import os
import re
import statistics
import sys
import time
import xml.sax.saxutils

# CiA 301 function codes (11-bit COB-ID = function code + node id).
NMT, SYNC, EMCY, TPDO1, RPDO1, TPDO2, RPDO2, TPDO3, RPDO3 = 0x000, 0x080, 0x080, 0x180, 0x200, 0x280, 0x300, 0x380, 0x400
SDO_TX, SDO_RX, HEARTBEAT = 0x580, 0x600, 0x700  # server → client, client → server
NMT_START, NMT_ENTER_PREOP = 0x01, 0x80
HB_BOOTUP, HB_OPERATIONAL, HB_PREOP = 0x00, 0x05, 0x7F
END_MARKER = 0x7FF  # not a CANopen COB-ID of nodes 1..127 (0x700 + 127 = 0x77F)

# The objects PDOs of a CiA 402 velocity drive carry: index → (name, signed).
PDO_OBJECTS = {
    0x6040: ("controlword", False), 0x6041: ("statusword", False), 0x6060: ("mode", True),
    0x6064: ("position", True), 0x606C: ("velocity", True), 0x60FF: ("target_velocity", True),
    0x2004: ("velocity", True),  # the kiwi amplifier's 16-bit form of 0x606C, 0.1 rad/s
}
# The layouts the kiwi master decodes (docs/can_protocol.md): (index, subindex, bits).
RPDO1_LAYOUT = [(0x6040, 0, 16), (0x60FF, 0, 32), (0x6060, 0, 8)]
TPDO1_LAYOUT = [(0x6064, 0, 32), (0x2004, 0, 16), (0x6041, 0, 16)]
CIA402_DEVICE_PROFILE = 0x0192
VENDOR_ID_KIWI = 0x4B495749
DEVICE_NAME = b"kiwi_servo"
MODE_CSV = 9  # cyclic synchronous velocity
# Controlwords of the CiA 402 enable sequence, and the statusword states (mask 0x6F).
CW_SHUTDOWN, CW_SWITCH_ON, CW_ENABLE_OPERATION = 0x0006, 0x0007, 0x000F
SW_SWITCHED_ON, SW_OPERATION_ENABLED = 0x23, 0x27

# Tolerances (real time in a VM: scheduling jitter, not drift, is what they absorb).
SYNC_MEAN_TOLERANCE = 0.10     # mean SYNC period within ±10 % of the nominal one
SYNC_MEDIAN_TOLERANCE = 0.10   # median within ±10 %
SYNC_IN_BAND_FRACTION = 0.80   # at least 80 % of the periods within 0.5 .. 1.5 × nominal
PDO_COUNT_TOLERANCE = 2        # TPDO1 / RPDO1 count per node vs SYNC count (issue #14)
TPDO_LATENCY_MEDIAN_S = 0.005  # SYNC → TPDO1, the amplifiers run at 1 kHz
# In an emulated VM (qemu TCG, --emulated) nothing runs in real time: the master skips the
# deadlines it cannot keep and the amplifiers answer late. There the rate checks keep what
# holds on any clock: the log's SYNC count the master's own, the SYNCs on the master's
# deadline grid (first to last SYNC = (SYNCs - 1 + deadlines the master skipped) periods,
# within the first and last SYNC's lateness, at most EMULATED_GRID_TOLERANCE_PERIODS: a loop
# that made up missed deadlines in a burst is shorter by the burst), every TPDO1 after its
# SYNC, at most EMULATED_LATE_FRACTION after the SYNC after next, and the median within one
# period. Single short periods are not a fault there: a cycle woken late, just before the next
# deadline, is followed by an on-time one (0.25 ms apart under TCG at load 3).
EMULATED_GRID_TOLERANCE_PERIODS = 20
EMULATED_LATE_FRACTION = 0.15
HEARTBEAT_MEAN_TOLERANCE = 0.15
HEARTBEAT_GAP_LIMIT_S = 1.0    # the master's heartbeat timeout (kiwi_test_master_bus_run)
SDO_RESPONSE_LIMIT_S = 0.5     # the master's SDO timeout
TRACKING_TOLERANCE = 0.05      # actual velocity vs target over the last 0.5 s of driving
SETTLE_S = 0.5


class Frame:
    __slots__ = ("t", "cob", "data", "line")

    def __init__(self, t, cob, data, line):
        self.t, self.cob, self.data, self.line = t, cob, data, line

    def __repr__(self):
        return "%.6f %03X#%s" % (self.t, self.cob, self.data.hex().upper())


LINE = re.compile(r"^\((\d+\.\d+)\)\s+(\S+)\s+([0-9A-Fa-f]+)#(.*)$")


def parse_log(path):
    """candump -L lines → Frames (standard data frames); anything else → `bad` lines."""
    frames, bad = [], []
    with open(path) as f:
        for number, raw in enumerate(f, 1):
            line = raw.strip()
            if not line:
                continue
            if line.startswith("DROPCOUNT"):  # candump -d: its socket lost frames
                bad.append("line %d: candump lost frames, the log is incomplete: %s" % (number, line))
                continue
            m = LINE.match(line)
            if not m:
                bad.append("line %d: not candump -L: %r" % (number, line))
                continue
            ident, payload = m.group(3), m.group(4)
            if len(ident) != 3 or payload.startswith(("R", "#")) or len(payload) % 2 or len(payload) > 16:
                bad.append("line %d: not a standard CAN data frame: %r" % (number, line))
                continue
            frames.append(Frame(float(m.group(1)), int(ident, 16), bytes.fromhex(payload), number))
    # candump reads frames from per-CPU queues: two frames sent on different CPUs within
    # microseconds may arrive swapped. The kernel's timestamp (taken when the frame went onto
    # vcan) is the bus order.
    frames.sort(key=lambda f: f.t)
    # bus_trace_test.sh's end marker: sent after both programs ended, logged last when candump
    # wrote everything.
    if frames and frames[-1].cob == END_MARKER and not frames[-1].data:
        frames.pop()
    else:
        bad.append("no end marker 0x%03X# as the last frame: the recording is incomplete" % END_MARKER)
    return frames, bad


def u_le(data):
    return int.from_bytes(data, "little")


def s_le(data):
    return int.from_bytes(data, "little", signed=True)


class Failure(Exception):
    pass


def require(condition, message):
    if not condition:
        raise Failure(message)


# --- SDO (CiA 301 §7.2.4.3) -------------------------------------------------------------

class Transfer:
    """One SDO transfer: client request(s) and the server's answers."""

    def __init__(self, node, kind, index, sub, t):
        self.node, self.kind, self.index, self.sub = node, kind, index, sub
        self.t_request, self.t_done = t, None
        self.data = b""            # upload: received; download: sent
        self.indicated_size = None
        self.segmented = False
        self.segments = 0
        self.toggles = []          # upload segments' toggle bits, as the server sent them
        self.abort = None          # (who, code)
        self.max_latency_s = 0.0
        self.t_last_request = t

    def name(self):
        return "node %d %s 0x%04X:%02X" % (self.node, self.kind, self.index, self.sub)

    def value(self):
        return u_le(self.data[:4])


def decode_sdo(frames, nodes):
    """Pairs every SDO request with its response. Returns (transfers, protocol errors)."""
    transfers, errors = [], []
    open_transfer = {n: None for n in nodes}
    for f in frames:
        if SDO_RX < f.cob <= SDO_RX + 0x7F and f.cob - SDO_RX in nodes:
            node, client = f.cob - SDO_RX, True
        elif SDO_TX < f.cob <= SDO_TX + 0x7F and f.cob - SDO_TX in nodes:
            node, client = f.cob - SDO_TX, False
        else:
            continue
        if len(f.data) != 8:
            errors.append("%r: SDO frame with DLC %d (8 required)" % (f, len(f.data)))
            continue
        cs, b0 = f.data[0] >> 5, f.data[0]
        index, sub = f.data[1] | f.data[2] << 8, f.data[3]
        tr = open_transfer[node]
        if client:
            if cs == 4:  # abort by the client
                if tr is None:
                    errors.append("%r: client abort without a transfer" % f)
                else:
                    tr.abort, tr.t_done = ("client", u_le(f.data[4:8])), f.t
                    open_transfer[node] = None
                continue
            if cs in (1, 2) and tr is not None:
                errors.append("%s: new request %r before the previous was answered" % (tr.name(), f))
                open_transfer[node] = None
            if cs == 2:  # initiate upload
                tr = Transfer(node, "upload", index, sub, f.t)
                transfers.append(tr)
                open_transfer[node] = tr
            elif cs == 1:  # initiate download
                tr = Transfer(node, "download", index, sub, f.t)
                expedited, size_indicated = b0 & 0x02, b0 & 0x01
                if expedited:
                    tr.data = f.data[4:8 - ((b0 >> 2) & 3)] if size_indicated else f.data[4:8]
                else:
                    errors.append("%s: segmented download (not used by the master)" % tr.name())
                transfers.append(tr)
                open_transfer[node] = tr
            elif cs == 3:  # upload segment request
                if tr is None or not tr.segmented:
                    errors.append("%r: upload segment request without a segmented upload" % f)
                    continue
                toggle = (b0 >> 4) & 1
                if toggle != tr.segments % 2:
                    errors.append("%s: segment request %d with toggle %d" % (tr.name(), tr.segments + 1, toggle))
                tr.t_last_request = f.t
            else:
                errors.append("%r: client command specifier %d not expected" % (f, cs))
            continue
        # Server → client.
        if tr is None:
            errors.append("%r: SDO response without a request" % f)
            continue
        tr.max_latency_s = max(tr.max_latency_s, f.t - tr.t_last_request)
        if cs == 4:
            tr.abort, tr.t_done = ("server", u_le(f.data[4:8])), f.t
            open_transfer[node] = None
        elif cs == 2 and tr.kind == "upload" and not tr.segmented:  # initiate upload response
            if (index, sub) != (tr.index, tr.sub):
                errors.append("%s: answered for 0x%04X:%02X" % (tr.name(), index, sub))
            if b0 & 0x02:  # expedited
                tr.data = f.data[4:8 - ((b0 >> 2) & 3)] if b0 & 0x01 else f.data[4:8]
                tr.t_done = f.t
                open_transfer[node] = None
            else:
                tr.segmented = True
                tr.indicated_size = u_le(f.data[4:8]) if b0 & 0x01 else None
        elif cs == 0 and tr.kind == "upload" and tr.segmented:  # upload segment response
            tr.toggles.append((b0 >> 4) & 1)
            unused = (b0 >> 1) & 7
            tr.data += f.data[1:8 - unused]
            tr.segments += 1
            if b0 & 0x01:  # last segment
                tr.t_done = f.t
                open_transfer[node] = None
        elif cs == 3 and tr.kind == "download":  # initiate download response
            if (index, sub) != (tr.index, tr.sub):
                errors.append("%s: answered for 0x%04X:%02X" % (tr.name(), index, sub))
            tr.t_done = f.t
            open_transfer[node] = None
        else:
            errors.append("%s: unexpected server command specifier %d in %r" % (tr.name(), cs, f))
    for node, tr in open_transfer.items():
        if tr is not None:
            errors.append("%s: never answered" % tr.name())
    return transfers, errors


# --- the checks --------------------------------------------------------------------------

class Trace:
    """The log with what the checks share: decoded SDO transfers, the NMT start per node."""

    def __init__(self, frames, nodes, args):
        self.frames, self.nodes, self.args = frames, nodes, args
        self.sync = [f for f in frames if f.cob == SYNC]
        self.nmt = [f for f in frames if f.cob == NMT]
        self.transfers, self.sdo_errors = decode_sdo(frames, nodes)
        self.facts = []  # "name: numbers" lines for the report

    def node_frames(self, base, node):
        return [f for f in self.frames if f.cob == base + node]

    def nmt_start(self, node):
        for f in self.nmt:
            if len(f.data) == 2 and f.data[0] == NMT_START and f.data[1] in (0, node):
                return f
        return None

    def final_preop(self):
        """The NMT that ends the run: enter Pre-operational for all, after the last SYNC."""
        if not self.nmt:
            return None
        f = self.nmt[-1]
        return f if f.data == bytes([NMT_ENTER_PREOP, 0]) else None

    def transfers_of(self, node):
        return [t for t in self.transfers if t.node == node]

    def mapping(self, node, comm, mapping):
        """The layout the downloads to `mapping` left, checked step by step against CiA 301's
        procedure; returns (layout [(index, sub, bits)], cob_id, transmission type)."""
        steps = [t for t in self.transfers_of(node) if t.kind == "download" and t.index in (comm, mapping)]
        require(steps, "node %d: no SDO download to 0x%04X/0x%04X (PDO not mapped)" % (node, comm, mapping))
        valid, count, entries, cob_id, transmission = True, None, {}, None, None
        for t in steps:
            require(t.abort is None and t.t_done is not None, "%s: not confirmed (abort %s)" % (t.name(), t.abort))
            v = t.value()
            if t.index == comm and t.sub == 1:
                valid, cob_id = not (v & 0x80000000), v & 0x7FF
                if valid:
                    require(count, "node %d: 0x%04X:01 made valid with no mapped object" % (node, comm))
            elif t.index == comm and t.sub == 2:
                transmission = v
            elif t.index == mapping and t.sub == 0:
                require(not valid, "%s while the PDO is valid (bit 31 of 0x%04X:01 not set)" % (t.name(), comm))
                require(v == 0 or len(entries) >= v, "%s = %d with %d entries written" % (t.name(), v, len(entries)))
                count = v
                if v == 0:
                    entries = {}
            elif t.index == mapping:
                require(not valid and count == 0,
                        "%s: an entry written while the PDO is valid or its count is not 0" % t.name())
                entries[t.sub] = v
        require(valid, "node %d: PDO 0x%04X left invalid (bit 31 of sub 1 set)" % (node, comm))
        layout = [(entries[k] >> 16, (entries[k] >> 8) & 0xFF, entries[k] & 0xFF) for k in range(1, count + 1)]
        return layout, cob_id, transmission


def decode_pdo(frame, layout):
    values, offset = {}, 0
    for index, _, bits in layout:
        raw = frame.data[offset // 8:(offset + bits) // 8]
        name, signed = PDO_OBJECTS.get(index, ("0x%04X" % index, False))
        values[name] = s_le(raw) if signed else u_le(raw)
        offset += bits
    return values


def check_log(tr, bad):
    require(tr.frames, "the log has no frames")
    require(not bad, "%d malformed lines, first: %s" % (len(bad), bad[0] if bad else ""))
    known = {NMT, SYNC}
    for n in tr.nodes:
        known |= {base + n for base in (EMCY, TPDO1, RPDO1, TPDO2, RPDO2, TPDO3, RPDO3, SDO_TX, SDO_RX, HEARTBEAT)}
    unknown = sorted({f.cob for f in tr.frames if f.cob not in known})
    require(not unknown, "frames with COB-IDs no node of %s uses: %s" % (tr.nodes, ", ".join("0x%03X" % c for c in unknown)))
    span = tr.frames[-1].t - tr.frames[0].t
    swapped = sum(1 for a, b in zip(sorted(tr.frames, key=lambda f: f.line), sorted(tr.frames, key=lambda f: f.line)[1:])
                  if b.t < a.t)
    tr.facts.append("log: %d frames over %.2f s (%d read out of timestamp order)" % (len(tr.frames), span, swapped))


def check_boot(tr):
    for n in tr.nodes:
        own = [f for f in tr.frames if f.cob in (HEARTBEAT + n, SDO_TX + n, TPDO1 + n, TPDO2 + n, EMCY + n)]
        require(own, "node %d: no frame at all" % n)
        first = own[0]
        require(first.cob == HEARTBEAT + n and first.data == bytes([HB_BOOTUP]),
                "node %d: first frame %r, not the boot-up heartbeat 0x%03X [00]" % (n, first, HEARTBEAT + n))
        bootups = [f for f in tr.node_frames(HEARTBEAT, n) if f.data == bytes([HB_BOOTUP])]
        require(len(bootups) == 1, "node %d: %d boot-up heartbeats (1 expected)" % (n, len(bootups)))
        requests = tr.node_frames(SDO_RX, n)
        require(requests and requests[0].t >= first.t, "node %d: an SDO request before its boot-up" % n)
        start = tr.nmt_start(n)
        require(start is not None and start.t > first.t, "node %d: no NMT start after its boot-up" % n)
        after_boot = [f for f in tr.node_frames(HEARTBEAT, n) if first.t < f.t < start.t]
        require(all(f.data == bytes([HB_PREOP]) for f in after_boot),
                "node %d: heartbeats between boot-up and NMT start not all Pre-operational (0x7F)" % n)
    tr.facts.append("boot: one boot-up heartbeat per node, first of its frames, before its SDO requests and NMT start")


def check_sdo_identification(tr):
    require(not tr.sdo_errors, "%d SDO protocol errors, first: %s" % (len(tr.sdo_errors), tr.sdo_errors[0] if tr.sdo_errors else ""))
    aborted = [t for t in tr.transfers if t.abort]
    require(not aborted, "aborted: " + "; ".join("%s by the %s, 0x%08X" % (t.name(), t.abort[0], t.abort[1]) for t in aborted))
    latency = max(t.max_latency_s for t in tr.transfers)
    require(latency <= SDO_RESPONSE_LIMIT_S, "an SDO response took %.3f s (limit %.1f s)" % (latency, SDO_RESPONSE_LIMIT_S))
    for n in tr.nodes:
        mine = tr.transfers_of(n)
        by_object = {(t.kind, t.index, t.sub): t for t in mine}
        require(mine and (mine[0].kind, mine[0].index) == ("upload", 0x1000),
                "node %d: the first SDO transfer is not the upload of 0x1000" % n)
        for key in [("upload", 0x1000, 0)] + [("upload", 0x1018, s) for s in (1, 2, 3, 4)] + \
                   [("upload", 0x1008, 0), ("download", 0x1017, 0)]:
            require(key in by_object, "node %d: no SDO %s of 0x%04X:%02X" % ((n,) + key))
        device_type = by_object[("upload", 0x1000, 0)]
        require(len(device_type.data) == 4 and device_type.value() & 0xFFFF == CIA402_DEVICE_PROFILE,
                "node %d: 0x1000 = %s, low 16 bits 0x%04X expected" % (n, device_type.data.hex(), CIA402_DEVICE_PROFILE))
        vendor = by_object[("upload", 0x1018, 1)]
        require(vendor.value() == VENDOR_ID_KIWI, "node %d: vendor id 0x%08X, 0x%08X expected" % (n, vendor.value(), VENDOR_ID_KIWI))
        name = by_object[("upload", 0x1008, 0)]
        require(name.segmented and name.segments >= 2,
                "node %d: 0x1008 not a segmented upload of at least 2 segments (%d)" % (n, name.segments))
        require(name.toggles == [k % 2 for k in range(name.segments)],
                "node %d: 0x1008 segment toggles %s" % (n, name.toggles))
        require(name.indicated_size in (None, len(name.data)),
                "node %d: 0x1008 indicated %s bytes, %d received" % (n, name.indicated_size, len(name.data)))
        require(name.data.rstrip(b"\0") == DEVICE_NAME, "node %d: device name %r, %r expected" % (n, name.data, DEVICE_NAME))
        heartbeat = by_object[("download", 0x1017, 0)]
        require(len(heartbeat.data) == 2 and heartbeat.value() == tr.args.heartbeat_ms,
                "node %d: 0x1017 written %s, %d ms (UNSIGNED16) expected" % (n, heartbeat.data.hex(), tr.args.heartbeat_ms))
        start = tr.nmt_start(n)
        require(all(t.t_done < start.t for t in mine), "node %d: an SDO transfer still running at NMT start" % n)
    tr.facts.append("sdo: %d transfers, %d request/response frames, 0 aborts, slowest response %.1f ms; "
                    "0x1000 = 0x%08X, 0x1008 = %r in %d segments" %
                    (len(tr.transfers), sum(1 for f in tr.frames if (f.cob & 0x780) in (SDO_TX, SDO_RX)),
                     latency * 1e3, device_type.value(), name.data.decode(errors="replace"), name.segments))


def check_pdo_mapping(tr):
    tr.layouts = {}
    for n in tr.nodes:
        rpdo, rpdo_cob, _ = tr.mapping(n, 0x1400, 0x1600)
        tpdo, tpdo_cob, transmission = tr.mapping(n, 0x1800, 0x1A00)
        require(rpdo == RPDO1_LAYOUT, "node %d: RPDO1 mapped to %s" % (n, rpdo))
        require(tpdo == TPDO1_LAYOUT, "node %d: TPDO1 mapped to %s" % (n, tpdo))
        require(rpdo_cob == RPDO1 + n and tpdo_cob == TPDO1 + n,
                "node %d: COB-IDs 0x%03X / 0x%03X" % (n, rpdo_cob, tpdo_cob))
        require(transmission == 1, "node %d: TPDO1 transmission type %s (1 = every SYNC expected)" % (n, transmission))
        last = max(t.t_done for t in tr.transfers_of(n))
        require(last < tr.nmt_start(n).t, "node %d: mapped after NMT start" % n)
        tr.layouts[n] = (rpdo, tpdo)
    tr.facts.append("pdo mapping: RPDO1 %d bits, TPDO1 %d bits per node, CiA 301 procedure, transmission type 1" %
                    (sum(b for _, _, b in RPDO1_LAYOUT), sum(b for _, _, b in TPDO1_LAYOUT)))


def check_nmt(tr):
    for n in tr.nodes:
        start = tr.nmt_start(n)
        require(start is not None, "node %d: no NMT start" % n)
        operational = [f for f in tr.node_frames(HEARTBEAT, n) if f.t > start.t and f.data == bytes([HB_OPERATIONAL])]
        require(operational, "node %d: no Operational heartbeat (0x05) after NMT start" % n)
        before = [f for f in tr.node_frames(TPDO1, n) if f.t < start.t]
        require(not before, "node %d: %d TPDO1 before NMT start" % (n, len(before)))
    final = tr.final_preop()
    require(final is not None and final.t > tr.sync[-1].t,
            "the run does not end with NMT enter Pre-operational [80 00] after the last SYNC")
    starts = [f for f in tr.nmt if f.data[0] == NMT_START]
    tr.facts.append("nmt: %d start frames (%s), operational heartbeats from every node, final [80 00]" %
                    (len(starts), " ".join(f.data.hex() for f in starts)))


def periods(times):
    return [b - a for a, b in zip(times, times[1:])]


def check_sync_rate(tr):
    try:
        _sync_rate(tr)
    except Failure as error:
        overruns = getattr(tr.args, "master_overruns", None)
        if overruns:  # say why, the check still fails
            raise Failure("%s; the master's own schedule overran %d deadlines (starved of CPU: see the host "
                          "load in the runner's output)" % (error, overruns))
        raise


def _sync_rate(tr):
    if tr.args.emulated:
        return _sync_rate_emulated(tr)
    nominal = tr.args.sync_period_ms / 1000.0
    require(len(tr.sync) >= 20, "%d SYNC frames (at least 20 expected)" % len(tr.sync))
    bad = [f for f in tr.sync if len(f.data) > 1]
    require(not bad, "SYNC with DLC > 1: %r" % bad[0] if bad else "")
    p = periods([f.t for f in tr.sync])
    mean, median = (tr.sync[-1].t - tr.sync[0].t) / len(p), statistics.median(p)
    in_band = sum(1 for x in p if 0.5 * nominal <= x <= 1.5 * nominal) / len(p)
    ordered = sorted(p)
    tr.facts.append("sync: %d frames, period mean %.3f ms, median %.3f ms, p5 %.3f ms, p95 %.3f ms, max %.3f ms, "
                    "%.1f %% within 0.5..1.5 x %.1f ms" %
                    (len(tr.sync), mean * 1e3, median * 1e3, ordered[len(p) // 20] * 1e3, ordered[-len(p) // 20] * 1e3,
                     ordered[-1] * 1e3, in_band * 100, nominal * 1e3))
    require(abs(mean - nominal) <= SYNC_MEAN_TOLERANCE * nominal,
            "mean SYNC period %.3f ms, %.1f ms ± %.0f %% expected" % (mean * 1e3, nominal * 1e3, SYNC_MEAN_TOLERANCE * 100))
    require(abs(median - nominal) <= SYNC_MEDIAN_TOLERANCE * nominal,
            "median SYNC period %.3f ms, %.1f ms ± %.0f %% expected" % (median * 1e3, nominal * 1e3, SYNC_MEDIAN_TOLERANCE * 100))
    require(in_band >= SYNC_IN_BAND_FRACTION, "%.1f %% of the SYNC periods within 0.5..1.5 x nominal (%.0f %% required)" %
            (in_band * 100, SYNC_IN_BAND_FRACTION * 100))
    if tr.args.master_sync_count is not None:
        require(tr.args.master_sync_count == len(tr.sync), "the master sent %d SYNC, the log has %d" %
                (tr.args.master_sync_count, len(tr.sync)))


def _sync_rate_emulated(tr):
    nominal = tr.args.sync_period_ms / 1000.0
    require(len(tr.sync) >= 20, "%d SYNC frames (at least 20 expected)" % len(tr.sync))
    bad = [f for f in tr.sync if len(f.data) > 1]
    require(not bad, "SYNC with DLC > 1: %r" % bad[0] if bad else "")
    times = [f.t for f in tr.sync]
    p = periods(times)
    span = times[-1] - times[0]
    ten = [b - a for a, b in zip(times, times[10:])]
    skipped = getattr(tr.args, "master_overruns", None)
    tr.facts.append("sync (emulated VM): %d frames over %.3f s, period mean %.3f ms, median %.3f ms, shortest %.3f ms, "
                    "shortest 10 periods %.1f ms; the master skipped %s deadlines" %
                    (len(tr.sync), span, span / len(p) * 1e3, statistics.median(p) * 1e3, min(p) * 1e3,
                     min(ten) * 1e3 if ten else float("nan"), "?" if skipped is None else skipped))
    require(tr.args.master_sync_count is not None, "the master's SYNC count is not in its output")
    require(tr.args.master_sync_count == len(tr.sync), "the master sent %d SYNC, the log has %d" %
            (tr.args.master_sync_count, len(tr.sync)))
    require(skipped is not None, "the master's skipped deadlines (overruns) are not in its output")
    grid_s = (len(tr.sync) - 1 + skipped) * nominal
    require(abs(span - grid_s) <= EMULATED_GRID_TOLERANCE_PERIODS * nominal,
            "first to last SYNC %.3f s, the master's deadlines %.3f s ((%d SYNC - 1 + %d skipped) x %.1f ms): "
            "off the deadline grid by more than %d periods" %
            (span, grid_s, len(tr.sync), skipped, nominal * 1e3, EMULATED_GRID_TOLERANCE_PERIODS))


def sync_window(tr, node):
    """SYNCs the node answers: after its NMT start, up to the final Pre-operational."""
    final = tr.final_preop()
    start, end = tr.nmt_start(node).t, final.t if final else float("inf")
    return [f for f in tr.sync if start < f.t < end]


def check_tpdo_per_sync(tr):
    for n in tr.nodes:
        syncs = sync_window(tr, n)
        _, layout = tr.layouts[n]
        tpdos = [f for f in tr.node_frames(TPDO1, n) if syncs and syncs[0].t <= f.t]
        length = sum(b for _, _, b in layout) // 8
        wrong = [f for f in tpdos if len(f.data) != length]
        require(not wrong, "node %d: TPDO1 with DLC %d (mapped %d bytes)" % (n, len(wrong[0].data) if wrong else 0, length))
        require(abs(len(tpdos) - len(syncs)) <= PDO_COUNT_TOLERANCE,
                "node %d: %d TPDO1 for %d SYNC (±%d)" % (n, len(tpdos), len(syncs), PDO_COUNT_TOLERANCE))
        # The k-th TPDO1 answers the k-th SYNC (the amplifier handles frames in order): each
        # one after its SYNC, before the SYNC after next, and soon after its own.
        latency = [f.t - sync.t for f, sync in zip(tpdos, syncs)]
        late = sum(1 for f, nxt in zip(tpdos, syncs[2:]) if f.t > nxt.t)
        early = sum(1 for x in latency if x < 0)
        median_latency = statistics.median(latency)
        tr.facts.append("tpdo node %d: %d TPDO1 / %d SYNC, SYNC -> TPDO1 median %.2f ms, max %.2f ms, %d after the "
                        "SYNC after next" % (n, len(tpdos), len(syncs), median_latency * 1e3, max(latency) * 1e3, late))
        late_allowed = int(EMULATED_LATE_FRACTION * len(syncs)) if tr.args.emulated else PDO_COUNT_TOLERANCE
        median_allowed = tr.args.sync_period_ms / 1000.0 if tr.args.emulated else TPDO_LATENCY_MEDIAN_S
        require(early == 0 and late <= late_allowed,
                "node %d: %d TPDO1 before their SYNC, %d after the SYNC after next (at most %d)" %
                (n, early, late, late_allowed))
        require(median_latency <= median_allowed, "node %d: median SYNC → TPDO1 %.2f ms (limit %.1f ms)" %
                (n, median_latency * 1e3, median_allowed * 1e3))



def check_rpdo_enable_and_target(tr):
    parts = []
    for n in tr.nodes:
        layout, tpdo_layout = tr.layouts[n]
        length = sum(b for _, _, b in layout) // 8
        rpdos = tr.node_frames(RPDO1, n)
        require(rpdos, "node %d: no RPDO1" % n)
        wrong = [f for f in rpdos if len(f.data) != length]
        require(not wrong, "node %d: %d RPDO1 with a DLC other than the mapped %d" % (n, len(wrong), length))
        require(abs(len(rpdos) - len(tr.sync)) <= PDO_COUNT_TOLERANCE,
                "node %d: %d RPDO1 for %d SYNC (±%d)" % (n, len(rpdos), len(tr.sync), PDO_COUNT_TOLERANCE))
        # A cycle is the RPDO1s, then the SYNC: exactly one RPDO1 of each node before each SYNC.
        k, per_cycle = 0, [0] * len(tr.sync)
        for f in rpdos:
            while k < len(tr.sync) and tr.sync[k].t < f.t:
                k += 1
            require(k < len(tr.sync), "node %d: an RPDO1 after the last SYNC (%r)" % (n, f))
            per_cycle[k] += 1
        odd = [c for c in per_cycle if c != 1]
        require(not odd, "node %d: %d cycles without exactly one RPDO1 before their SYNC" % (n, len(odd)))
        decoded = [(f, decode_pdo(f, layout)) for f in rpdos]
        modes = {v["mode"] for _, v in decoded}
        require(modes == {MODE_CSV}, "node %d: modes of operation %s (9, csv, expected)" % (n, sorted(modes)))
        # The enable sequence: shutdown, switch on, enable operation, in that order.
        words = [v["controlword"] for _, v in decoded]
        firsts = [words.index(w) if w in words else -1 for w in (CW_SHUTDOWN, CW_SWITCH_ON, CW_ENABLE_OPERATION)]
        require(-1 not in firsts and firsts == sorted(firsts),
                "node %d: controlwords 0x0006, 0x0007, 0x000F not in that order (first at %s)" % (n, firsts))
        enabled = [k for k, w in enumerate(words) if w == CW_ENABLE_OPERATION]
        require(enabled == list(range(enabled[0], enabled[-1] + 1)),
                "node %d: controlword 0x000F interrupted after enable" % n)
        run = decoded[enabled[0]:enabled[-1] + 1]
        targets = [v["target_velocity"] for _, v in run]
        driving = [(f, v) for f, v in run if v["target_velocity"] != 0]
        require(driving, "node %d: no RPDO1 with a non-zero target" % n)
        driving_s = driving[-1][0].t - driving[0][0].t
        require(driving_s >= 0.9 * tr.args.drive_s, "node %d: non-zero targets for %.2f s, %.1f s expected" %
                (n, driving_s, tr.args.drive_s))
        target = driving[0][1]["target_velocity"]
        require(all(v["target_velocity"] == target for _, v in driving),
                "node %d: targets while driving not constant: %s" % (n, sorted({v['target_velocity'] for _, v in driving})))
        outside = [v["target_velocity"] for k, (_, v) in enumerate(decoded) if v["controlword"] != CW_ENABLE_OPERATION]
        require(not any(outside), "node %d: a non-zero target without controlword 0x000F" % n)
        # The drive followed: Operation enabled after the 0x000F, actual velocity ≈ target.
        tpdos = [(f, decode_pdo(f, tpdo_layout)) for f in tr.node_frames(TPDO1, n)]
        states = [v["statusword"] & 0x6F for f, v in tpdos if f.t > run[0][0].t]
        require(SW_OPERATION_ENABLED in states, "node %d: statusword never Operation enabled after 0x000F" % n)
        end = driving[-1][0].t
        window = [v["velocity"] for f, v in tpdos if end - SETTLE_S <= f.t <= end]
        require(window, "node %d: no TPDO1 in the last %.1f s of driving" % (n, SETTLE_S))
        actual = statistics.mean(window) * 100.0  # 0.1 rad/s → mrad/s
        require(abs(actual - target) <= TRACKING_TOLERANCE * abs(target),
                "node %d: actual velocity %.0f mrad/s over the last %.1f s, target %d mrad/s (±%.0f %%)" %
                (n, actual, SETTLE_S, target, TRACKING_TOLERANCE * 100))
        # Parked at the end: disable operation (0x0007), the drive Switched on.
        require(words[-1] == CW_SWITCH_ON, "node %d: last controlword 0x%04X (0x0007 expected)" % (n, words[-1]))
        last_state = [v["statusword"] & 0x6F for _, v in tpdos][-1]
        require(last_state == SW_SWITCHED_ON, "node %d: last statusword state 0x%02X (Switched on 0x23 expected)" %
                (n, last_state))
        parts.append("node %d %d RPDO1, %d with 0x000F, %d driving at %d mrad/s for %.2f s, actual %.0f mrad/s" %
                     (n, len(rpdos), len(run), len(driving), target, driving_s, actual))
    tr.facts.append("rpdo: " + "; ".join(parts))


def check_heartbeat_period(tr):
    """After the 0x1017 write: never faster than the period written (the amplifiers' own clock
    cannot run ahead), and no gap longer than the master's supervision timeout. The upper bound
    is loose on purpose: in an emulated VM the amplifiers' clock falls behind the wall clock
    when the host is loaded (the SYNC checks carry the timing)."""
    nominal = tr.args.heartbeat_ms / 1000.0
    parts = []
    for n in tr.nodes:
        written = [t for t in tr.transfers_of(n) if (t.kind, t.index) == ("download", 0x1017)][0]
        end = tr.final_preop().t if tr.final_preop() else tr.frames[-1].t
        beats = [f.t for f in tr.node_frames(HEARTBEAT, n) if written.t_done + 0.5 * nominal < f.t <= end]
        require(len(beats) >= 3, "node %d: %d heartbeats after 0x1017 was written (at least 3 expected)" % (n, len(beats)))
        gaps = periods([written.t_done] + beats + [end])
        mean = (beats[-1] - beats[0]) / (len(beats) - 1)
        parts.append("node %d mean %.1f ms, longest gap %.1f ms over %d" % (n, mean * 1e3, max(gaps) * 1e3, len(beats)))
        require(mean >= (1 - HEARTBEAT_MEAN_TOLERANCE) * nominal,
                "node %d: heartbeat period %.1f ms after 0x1017 = %d ms was written (not below %.0f %% of it)" %
                (n, mean * 1e3, tr.args.heartbeat_ms, (1 - HEARTBEAT_MEAN_TOLERANCE) * 100))
        require(max(gaps) <= HEARTBEAT_GAP_LIMIT_S, "node %d: %.0f ms without a heartbeat (limit %.0f ms)" %
                (n, max(gaps) * 1e3, HEARTBEAT_GAP_LIMIT_S * 1e3))
    tr.facts.append("heartbeat: " + ", ".join(parts))


def check_no_emcy(tr):
    emcy = [f for f in tr.frames if f.cob in {EMCY + n for n in tr.nodes}]
    require(not emcy, "%d EMCY frames, first %r" % (len(emcy), emcy[0] if emcy else None))


def check_programs(tr):
    require(tr.args.master_rc is not None, "the master's exit status is unknown")
    require(tr.args.master_rc == 0, "the master exited %d: %s" % (tr.args.master_rc, tr.args.master_last_line))
    if tr.args.stack_rc is not None:
        require(tr.args.stack_rc == 0, "the amplifier stack exited %d (0 expected after SIGTERM)" % tr.args.stack_rc)


CHECKS = [
    ("programs_run", check_programs),
    ("log", None),  # needs the malformed lines
    ("boot", check_boot),
    ("sdo_identification", check_sdo_identification),
    ("pdo_mapping", check_pdo_mapping),
    ("nmt_start", check_nmt),
    ("sync_rate", check_sync_rate),
    ("tpdo_per_sync", check_tpdo_per_sync),
    ("rpdo_enable_and_target", check_rpdo_enable_and_target),
    ("heartbeat_period", check_heartbeat_period),
    ("no_emcy", check_no_emcy),
]
# A check that needs an earlier one's result is reported as failed when that one failed.
NEEDS = {"pdo_mapping": "sdo_identification", "tpdo_per_sync": "pdo_mapping", "rpdo_enable_and_target": "pdo_mapping"}


def write_junit(path, results, suite="canopen_bus_trace"):
    failures = sum(1 for _, message, _ in results if message)
    lines = ['<?xml version="1.0" encoding="UTF-8"?>',
             '<testsuite name="%s" tests="%d" failures="%d" errors="0" time="%.3f">'
             % (suite, len(results), failures, sum(s for _, _, s in results))]
    for name, message, seconds in results:
        lines.append('  <testcase classname="%s" name="%s" time="%.3f">' % (suite, name, seconds))
        if message:
            lines.append("    <failure message=%s/>" % xml.sax.saxutils.quoteattr(message))
        lines.append("  </testcase>")
    lines.append("</testsuite>")
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    with open(path, "w") as f:
        f.write("\n".join(lines) + "\n")


def run(args):
    results = []
    try:
        frames, bad = parse_log(args.log)
    except OSError as error:
        results.append(("log", "cannot read the candump log: %s" % error, 0.0))
        return results, []
    tr = Trace(frames, args.nodes, args)
    failed = set()
    for name, check in CHECKS:
        start = time.time()
        message = None
        if name in NEEDS and NEEDS[name] in failed:
            message = "not checked: %s failed" % NEEDS[name]
        else:
            try:
                check_log(tr, bad) if check is None else check(tr)
            except Failure as error:
                message = str(error)
            except (IndexError, KeyError, TypeError, ValueError, AttributeError, statistics.StatisticsError) as error:
                message = "the log lacks what this check needs (%s: %s)" % (type(error).__name__, error)
        if message:
            failed.add(name)
        results.append((name, message, time.time() - start))
    return results, tr.facts


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("log")
    parser.add_argument("--junit", required=True)
    parser.add_argument("--nodes", default="1,2,3", type=lambda s: [int(x) for x in s.split(",")])
    parser.add_argument("--sync-period-ms", type=float, default=10.0)
    parser.add_argument("--heartbeat-ms", type=int, default=50, help="the value the master writes to 0x1017")
    parser.add_argument("--drive-s", type=float, default=2.0, help="seconds the master drives with references")
    parser.add_argument("--master-rc", type=int)
    parser.add_argument("--stack-rc", type=int)
    parser.add_argument("--emulated", action="store_true",
                        help="recorded in an emulated VM: rate checks that hold without real time (see above)")
    parser.add_argument("--master-output", help="the master's stdout+stderr (MASTER_SYNC_COUNT=, last line)")
    args = parser.parse_args()
    args.master_sync_count, args.master_last_line, args.master_overruns = None, "(no output)", None
    if args.master_output and os.path.exists(args.master_output):
        with open(args.master_output, errors="replace") as f:
            lines = [l.strip() for l in f if l.strip()]
        for line in lines:
            if line.startswith("MASTER_SYNC_COUNT="):
                args.master_sync_count = int(line.split("=", 1)[1])
            overruns = re.search(r"; overruns (\d+)$", line)
            if line.startswith("master tx:") and overruns:
                args.master_overruns = int(overruns.group(1))
        errors = [l for l in lines if l.startswith("kiwi_test_master_bus_run:")]
        args.master_last_line = (errors or lines or ["(no output)"])[-1]
    results, facts = run(args)
    write_junit(args.junit, results)
    for line in facts:
        print("  " + line)
    for name, message, _ in results:
        print("%-24s %s" % (name, "FAILED: " + message if message else "ok"))
    failed = sum(1 for _, m, _ in results if m)
    print("canopen trace check: %d checks, %d failed" % (len(results), failed))
    return 0 if results and not failed else 1


if __name__ == "__main__":
    sys.exit(main())
