#!/bin/bash
# bus_trace_test.sh --junit FILE MASTER_BIN STACK_BIN
#
# The master and three firmware amplifiers on a kernel CAN bus, recorded by can-utils:
# `candump -L vcan0` runs while STACK_BIN (kiwi_amplifier_stack) boots the amplifiers and
# MASTER_BIN (kiwi_test_master_bus_run) commissions them by SDO, maps their PDOs and drives
# them at 100 Hz SYNC. Then test/can/canopen_trace_check.py decodes the log on its own
# (CiA 301 / 402, not the package's codec) and writes the JUnit FILE, one case per check.
# Where vcan0 exists: on this host if its kernel has vcan, else inside the qemu VM of
# tools/vcan_vm (never a silent skip: a VM that cannot run fails the test, exit 124/125).
# The log, the programs' output and the decoder's report stay in FILE's folder, bus_trace_vcan/.
# Env: KIWI_BUS_TRACE_DRIVE_S (default 2) seconds of driving.
set -u
HERE=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
REPO=$(cd "$HERE/../.." && pwd)
interface=vcan0
drive_s=${KIWI_BUS_TRACE_DRIVE_S:-2}
heartbeat_ms=50
rate_hz=100
# The recording's deadlines (seconds): candump listening, the three boot-ups, the master's
# run, the Pre-operational heartbeats after it, the end marker logged. The VM's timeout is
# their sum plus VM_BOOT_LIMIT_S for booting and powering off (measured under TCG at load 4-7
# on 2 CPUs: 8-32 s).
LISTEN_LIMIT_S=20 BOOTUP_LIMIT_S=30 MASTER_LIMIT_S=60 HEARTBEAT_LIMIT_S=10 END_LIMIT_S=20
RECORD_LIMIT_S=$((LISTEN_LIMIT_S + BOOTUP_LIMIT_S + MASTER_LIMIT_S + HEARTBEAT_LIMIT_S + END_LIMIT_S))
VM_BOOT_LIMIT_S=150

# --- inside: record the bus (on the host's vcan0 or in the VM) ------------------------------
if [ "${1:-}" = --record ]; then
  [ $# -eq 4 ] || { echo "usage: $0 --record DIR MASTER_BIN STACK_BIN" >&2; exit 2; }
  dir=$2 master=$3 stack=$4
  ip link set "$interface" up 2>/dev/null || true
  # In the VM (its own kernel, nothing else runs there) the amplifiers and the master get
  # real-time priority over the guest's housekeeping, candump above them: it must not lose
  # frames (8 MiB socket buffer; -d reports drops as DROPCOUNT lines, which fail the check).
  # On a host, no priorities.
  realtime=() recorder=()
  if [ "${KIWI_IN_VCAN_VM:-0}" = 1 ] && command -v chrt >/dev/null; then
    realtime=(chrt -f 50) recorder=(chrt -f 60)
  fi
  # The log is written line by line to a local file (in the VM: RAM, not the 9p share),
  # so the runner sees how far candump has got.
  work=$(mktemp -d /tmp/kiwi_bus_trace.XXXXXX)
  log=$work/candump.log
  dump="" stack_pid=""
  # However the recording ends (a timeout's signal included): no candump or amplifier stack
  # left running, whatever was logged kept in DIR, the scratch folder removed.
  cleanup() {
    [ -n "$stack_pid" ] && kill "$stack_pid" 2>/dev/null
    [ -n "$dump" ] && kill "$dump" 2>/dev/null
    [ -f "$log" ] && [ ! -f "$dir/candump.log" ] && cp "$log" "$dir/candump.log"
    rm -rf "$work"
  }
  trap cleanup EXIT
  trap 'exit 143' TERM INT
  # Every wait below is on a condition with its own deadline (wall clock, not a count of
  # polls: under TCG on a loaded host each poll's fork takes far longer than its sleep). Their
  # sum bounds the recording: RECORD_LIMIT_S, which the VM's timeout adds its boot to.
  now_us() { now=${EPOCHREALTIME/[.,]/}; }
  wait_until() {  # $1 = seconds, the rest a command: polled every 50 ms until it succeeds
    local limit_s=$1 deadline; shift
    now_us; deadline=$((now + limit_s * 1000000))
    until "$@"; do
      now_us; [ "$now" -lt "$deadline" ] || return 1
      read -rt 0.05 -u "$pause_fd"; polls=$((polls + 1))  # a 50 ms pause without a fork
    done
  }
  # The conditions and the pause between them use bash builtins only: under TCG a fork and
  # exec (from the 9p root) takes seconds, a builtin read of the log milliseconds. The pause
  # is a read with a timeout on a FIFO nobody writes.
  mkfifo "$work/pause" && exec {pause_fd}<>"$work/pause"
  lines=()
  read_log() { mapfile -t lines <"$log"; }
  logged() {  # $1 = the end of a line, e.g. " 701#00": a line of the log ends with it
    local line
    read_log
    for line in "${lines[@]}"; do [[ $line == *"$1" ]] && return 0; done
    return 1
  }
  # Each phase's wall time (and when the recording began: in the VM, the end of its boot).
  now_us; phase_start=$now polls=0
  echo "start_us $now" >"$dir/phases.txt"
  phase() {  # with the polls its wait made (a poll's cost: the phase's time / polls)
    now_us; echo "$1 $(( (now - phase_start) / 1000 )) $polls" >>"$dir/phases.txt"; phase_start=$now polls=0
  }
  receivers() {  # count = raw sockets on the interface receiving every frame (candump, no filter)
    local device id mask rest
    count=0
    while read -r device id mask rest; do
      [[ $device == "$interface" && $mask =~ ^0+$ ]] && count=$((count + 1))
    done </proc/net/can/rcvlist_all
    return 0
  }
  more_receivers_than() { receivers && [ "$count" -gt "$1" ]; }
  all_bootups_logged() {
    local node
    for node in 1 2 3; do logged " 70$node#00" || return 1; done
  }
  # After the master's final NMT (enter Pre-operational, all nodes): a Pre-operational
  # heartbeat of every node, the amplifiers' answer to it.
  preop_heartbeats_logged() {
    local k seen=""
    read_log
    for ((k = ${#lines[@]} - 1; k >= 0; k--)); do
      case ${lines[k]} in
        *" 000#8000") [ ${#seen} -eq 3 ]; return ;;
        *" 70"[1-3]"#7F") [[ $seen == *"${lines[k]: -4:1}"* ]] || seen+=${lines[k]: -4:1} ;;
      esac
    done
    return 1
  }
  [ -r /proc/net/can/rcvlist_all ] || echo "/proc/net/can/rcvlist_all not readable: cannot tell when candump listens" >>"$dir/candump.err"
  receivers; before=$count
  "${recorder[@]}" stdbuf -oL candump -d -r 8388608 -L "$interface" >"$log" 2>>"$dir/candump.err" &
  dump=$!
  # Nothing is sent before candump's socket receives (its boot-ups are the first frames checked).
  wait_until "$LISTEN_LIMIT_S" more_receivers_than "$before" ||
    echo "candump did not listen on $interface within $LISTEN_LIMIT_S s" >>"$dir/candump.err"
  phase listen
  "${realtime[@]}" "$stack" "$interface" >"$dir/stack.out" 2>&1 &
  stack_pid=$!
  # The master starts once the three boot-ups are on the bus (the CANopen start-up order).
  wait_until "$BOOTUP_LIMIT_S" all_bootups_logged ||
    echo "not every boot-up (701, 702, 703 #00) logged within $BOOTUP_LIMIT_S s" >>"$dir/candump.err"
  phase bootups
  timeout "$MASTER_LIMIT_S" "${realtime[@]}" "$master" "$interface" --rate-hz "$rate_hz" --drive-s "$drive_s" \
    --heartbeat-ms "$heartbeat_ms" >"$dir/master.out" 2>&1
  echo $? >"$dir/master.rc"
  phase master
  if logged " 000#8000"; then
    wait_until "$HEARTBEAT_LIMIT_S" preop_heartbeats_logged ||
      echo "not every node's Pre-operational heartbeat logged within $HEARTBEAT_LIMIT_S s of the final NMT" >>"$dir/candump.err"
  fi
  phase preop_heartbeats
  kill "$stack_pid" 2>/dev/null; wait "$stack_pid"; echo $? >"$dir/stack.rc"; stack_pid=""
  # The end marker (0x7FF, no node's COB-ID, after both programs ended): once candump has
  # written it, it has written every frame before it.
  cansend "$interface" 7FF#
  wait_until "$END_LIMIT_S" logged " 7FF#" ||
    echo "candump did not log the end marker within $END_LIMIT_S s" >>"$dir/candump.err"
  phase end_marker
  kill "$dump" 2>/dev/null; wait "$dump" 2>/dev/null; dump=""
  cp "$log" "$dir/candump.log"
  exit 0  # the checks run outside, on what was recorded (master.rc, stack.rc, the log)
fi

# --- outside: run the recording where vcan0 is, then decode ---------------------------------
[ $# -eq 4 ] && [ "$1" = --junit ] || { echo "usage: $0 --junit FILE MASTER_BIN STACK_BIN" >&2; exit 2; }
junit=$(realpath -m "$2")
source "$REPO/scripts/junit.sh"
fail_junit() {  # $1 = message: the whole test fails with it (no log to decode)
  echo "bus trace test: FAILED: $1" >&2
  junit_begin canopen_bus_trace
  junit_case vcan_environment 0 "$1"
  junit_end "$junit"
  exit 1
}
master=$(realpath -e "$3") || fail_junit "master binary '$3' not found"
stack=$(realpath -e "$4") || fail_junit "amplifier stack '$4' not found"
command -v candump >/dev/null || fail_junit "candump not found (Debian package can-utils, scripts/setup.sh)"
dir=$(dirname "$junit")/bus_trace_vcan
rm -rf "$dir" && mkdir -p "$dir"
start_s=$SECONDS
start_us=${EPOCHREALTIME/[.,]/}

host_vcan=0
if ip -d link show "$interface" 2>/dev/null | grep -q ' vcan '; then
  host_vcan=1
elif [ "$(id -u)" -eq 0 ] && { modprobe vcan 2>/dev/null; ip link add dev "$interface" type vcan 2>/dev/null; }; then
  host_vcan=2                                   # created here, deleted after
fi
if [ "$host_vcan" != 0 ]; then
  bash "$HERE/bus_trace_test.sh" --record "$dir" "$master" "$stack"
  rc=$?
  [ "$host_vcan" = 2 ] && ip link delete "$interface" 2>/dev/null
  where="on host $interface"
  emulated=()
else
  VM_RW_DIRS=$dir VM_CAN_INTERFACES=$interface VM_TIMEOUT_S=$((VM_BOOT_LIMIT_S + RECORD_LIMIT_S)) \
    bash "$REPO/tools/vcan_vm/run_in_vm.sh" bash "$HERE/bus_trace_test.sh" --record "$dir" "$master" "$stack"
  rc=$?
  where="inside qemu VM (host kernel has no CAN)"
  emulated=(--emulated)
fi
record_s=$((SECONDS - start_s))
if [ "$rc" -ne 0 ]; then
  fail_junit "recording the bus $where exited $rc (124/125: the VM timed out or could not run); nothing was tested"
fi
echo "bus trace test: recorded $where in ${record_s} s: $(wc -l <"$dir/candump.log") frames; master exit $(cat "$dir/master.rc")"
# Where the time went: before the recording began (the VM's boot, or nothing on a host), then
# each phase of it (the VM's clock is the host's).
if [ -s "$dir/phases.txt" ]; then
  began_us=$(awk '$1 == "start_us" {print $2}' "$dir/phases.txt")
  echo "  time: $(( (began_us - start_us) / 1000 )) ms before recording (VM boot), then" \
    "$(awk '$1 != "start_us" {printf "%s%s %s ms (%s polls)", sep, $1, $2, $3; sep = ", "}' "$dir/phases.txt")"
fi
sed 's/^/  master: /' "$dir/master.out"
[ -s "$dir/candump.err" ] && sed 's/^/  recording: /' "$dir/candump.err"
# Real time in an emulated VM depends on what else the host runs: the timing checks' numbers
# come with the host's load.
echo "  host: load average $(cut -d' ' -f1-3 /proc/loadavg) on $(nproc) CPUs"
/usr/bin/python3 "$HERE/canopen_trace_check.py" "$dir/candump.log" --junit "$junit" --nodes 1,2,3 \
  --sync-period-ms "$(awk "BEGIN {print 1000 / $rate_hz}")" --heartbeat-ms "$heartbeat_ms" --drive-s "$drive_s" \
  --master-rc "$(cat "$dir/master.rc")" --stack-rc "$(cat "$dir/stack.rc")" --master-output "$dir/master.out" "${emulated[@]}" | tee "$dir/check.txt"
exit "${PIPESTATUS[0]}"
