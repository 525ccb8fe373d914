#!/bin/bash
# Timing benchmark of kiwi_controller_node (docs/node.md "Benchmark"): numbers and a verdict
# per target, never a pass/fail test (exit 0 whatever the verdicts; 2 when it cannot run).
# Usage: test/node/benchmark.sh [RATE_HZ] [SECONDS] [RT_PRIORITY]   (defaults 1000 60 80)
# Runs roscore, three firmware amplifiers (kiwi_amplifier_stack) and the node on a private
# UDP bus and publishes cmd_vel at 50 Hz. Beside the node, for the same time and at the same
# priority, kiwi_loop_floor runs the node's own loop (src/loop) with a fixed 15 µs of
# arithmetic as its work: both see the same stalls of this machine, so the node's start
# jitter is compared with the platform's floor measured side by side. Prints the machine,
# the node's timing report and the floor's line (JSON), and the verdicts:
#   start jitter   the node's fraction of deadlines whose cycle started within 250 µs
#                  (a skipped deadline counts as late) >= the floor's - 0.1 percentage points
#   own compute    what a cycle computes itself, the limiter and the master's decode/encode
#                  (its parts poll + compute + send without the transport's system calls)
#                  <= 10 µs at p99; the transport's time and the rest of the work (odometry,
#                  the command read) are reported apart
# Needs a built workspace sourced (KIWI_WS/devel/setup.bash) and root (or CAP_SYS_NICE) for
# SCHED_FIFO.
# FLOOR=0: the node alone (no floor beside it, no jitter verdict).
# ISOLATE=1: the control loop alone on CPU 1 (`loop_cpu 1`, the floor `taskset -c 1`), the
# node's other threads and the amplifiers on CPU 0.
# OUT=FILE: also writes {"machine", "node", "floor", "verdicts"} as one JSON object to FILE.
set -eu
source "$(dirname "$0")/../../scripts/help.sh"
kiwi_help_if_asked "$0" "$@"
rate=${1:-1000}; seconds=${2:-60}; prio=${3:-80}
port=$((31000 + RANDOM % 1000)); ros_port=$((12000 + RANDOM % 1000))
bus="udp://239.255.0.1:$port"
here=$(cd "$(dirname "$0")/../.." && pwd)
bin=$(dirname "$(catkin_find kiwi_controller kiwi_controller_node 2>/dev/null | head -1)")
[ -x "$bin/kiwi_controller_node" ] || { echo "benchmark: build and source the workspace first" >&2; exit 2; }
[ -x "$bin/kiwi_loop_floor" ] || { echo "benchmark: kiwi_loop_floor is not built" >&2; exit 2; }
floor=${FLOOR:-1}

# The machine: cores, kernel, its preemption model (debugfs when mounted, else the boot log,
# else what uname -v says it was built with).
preempt=""
[ -r /sys/kernel/debug/sched/preempt ] && preempt="$(cat /sys/kernel/debug/sched/preempt) (debugfs; active in parentheses)"
[ -z "$preempt" ] && preempt=$(dmesg 2>/dev/null | grep -o 'Dynamic Preempt: [a-z]*' | tail -1 || true)
[ -z "$preempt" ] && preempt="unknown (uname -v: $(uname -v | grep -o 'PREEMPT[_A-Z]*' | tr '\n' ' '))"
cmdline_preempt=$(grep -o 'preempt=[a-z]*' /proc/cmdline 2>/dev/null || true)
machine="nproc $(nproc), kernel $(uname -r), uname -v '$(uname -v)', preempt model: $preempt${cmdline_preempt:+ ($cmdline_preempt)}, load average $(cut -d' ' -f1-3 /proc/loadavg) at the start"

export ROS_MASTER_URI=http://localhost:$ros_port
out=$(mktemp -d)
amps=""; pub=""; floor_pid=""
roscore -p "$ros_port" > "$out/roscore.log" 2>&1 & core=$!
trap 'kill $core $amps $pub $floor_pid 2>/dev/null; wait 2>/dev/null' EXIT
for _ in $(seq 1 60); do rosparam list > /dev/null 2>&1 && break; sleep 0.5; done  # a loaded machine starts roscore slowly
rosparam list > /dev/null 2>&1 || { echo "benchmark: roscore did not start in 30 s" >&2; cat "$out/roscore.log" >&2; exit 2; }
on_cpu0=(); on_cpu1=()
[ "${ISOLATE:-0}" = 1 ] && { on_cpu0=(taskset -c 0); on_cpu1=(taskset -c 1); }
"${on_cpu0[@]}" "$bin/kiwi_amplifier_stack" "$bus" $((seconds + 12)) 2> "$out/amps.log" & amps=$!
rosparam load "$here/config/controller.yaml" /kiwi_controller
rosparam load "$here/config/ethon.yaml" /kiwi_controller
rosparam set /kiwi_controller/robot/motor/gear_ratio 20.0       # the stack's reference motor
rosparam set /kiwi_controller/robot/motor/speed_constant 0.01
rosparam set /kiwi_controller/can_interface "$bus"
rosparam set /kiwi_controller/control_rate_hz "$rate"
# The node's compute is timed at rates no classical CAN bus carries with this mapping (1 kHz
# needs 124 % of 1 Mbit/s, docs/can_protocol.md "Bus load"): the userspace bus has no bitrate.
rosparam set /kiwi_controller/can_bitrate_bps 0
rosparam set /kiwi_controller/realtime_priority "$prio"
rosparam set /kiwi_controller/timing_report_path "$out/timing.json"
[ "${ISOLATE:-0}" = 1 ] && rosparam set /kiwi_controller/loop_cpu 1
busy_wait_us=$(rosparam get /kiwi_controller/busy_wait_us)
"${on_cpu0[@]}" "$bin/kiwi_controller_node" > "$out/node.log" 2>&1 & node=$!
# The floor over the node's whole run: its start-up (2 s), then the cmd_vel phase.
if [ "$floor" = 1 ]; then
  "${on_cpu1[@]}" "$bin/kiwi_loop_floor" "$rate" $((seconds + 2)) "$prio" "$busy_wait_us" 15 > "$out/floor.json" 2> "$out/floor.err" &
  floor_pid=$!
fi
sleep 2
rostopic pub -r 50 /cmd_vel geometry_msgs/Twist '{linear: {x: 0.3, y: 0.1}, angular: {z: 0.2}}' > /dev/null 2>&1 & pub=$!
sleep "$seconds"
[ -n "$floor_pid" ] && { wait "$floor_pid" || true; floor_pid=""; }
rss_kB=$(awk '/VmRSS/ {print $2}' /proc/$node/status)
kill $pub; pub=""; kill -INT $node; wait $node || true
[ -s "$out/timing.json" ] || { echo "benchmark: the node wrote no timing report" >&2; cat "$out/node.log" >&2; exit 2; }
[ "$floor" != 1 ] || [ -s "$out/floor.json" ] || { echo "benchmark: kiwi_loop_floor printed nothing" >&2; cat "$out/floor.err" >&2; exit 2; }

echo "machine: $machine"
echo "run: rate ${rate} Hz, ${seconds} s of cmd_vel, realtime_priority ${prio}, busy_wait_us ${busy_wait_us}, RSS at the end ${rss_kB} kB${ISOLATE:+, ISOLATE=$ISOLATE}"
echo "node: $(cat "$out/timing.json")"
[ "$floor" = 1 ] && echo "floor: $(cat "$out/floor.json")   (kiwi_loop_floor $rate $((seconds + 2)) $prio $busy_wait_us 15, beside the node)"
/usr/bin/python3 - "$out/timing.json" "$out/floor.json" "$machine" "${OUT:-}" <<'PY'
import json, os, sys
node = json.load(open(sys.argv[1]))
floor = json.load(open(sys.argv[2])) if os.path.exists(sys.argv[2]) and os.path.getsize(sys.argv[2]) > 0 else None
verdicts = {}
if floor is not None:
    n, f = 100 * node['fraction_within_250us'], 100 * floor['fraction_within_250us']
    met = n >= f - 0.1
    verdicts['start_jitter'] = {'node_percent': n, 'floor_percent': f, 'target': 'node >= floor - 0.1 percentage points', 'met': met}
    print('target start jitter: node %.3f %% of %d deadlines within 250 us (%d late, %d skipped) vs floor %.3f %% of %d (%d skipped) side by side: '
          'node - floor = %+.3f percentage points, target >= -0.1: %s' % (
              n, node['cycles'] + node['deadlines_skipped'], node['late_250us'], node['deadlines_skipped'],
              f, floor['deadlines'], floor['skipped'], n - f, 'MET' if met else 'NOT MET'))
own = node['own_compute_p99_us']
verdicts['own_compute'] = {'p99_us': own, 'target': 'p99 <= 10 us', 'met': own <= 10}
print('target own compute (limiter and master, without the transport): p50 %d / p99 %d / p99.9 %d / max %d us, target p99 <= 10 us: %s' % (
    node['own_compute_p50_us'], own, node['own_compute_p999_us'], node['own_compute_max_us'], 'MET' if own <= 10 else 'NOT MET'))
print('  of it: limiter and gating p50 %d / p99 %d us, master decode/encode p50 %d / p99 %d us' % (
    node['compute_p50_us'], node['compute_p99_us'], node['master_p50_us'], node['master_p99_us']))
print('apart: the transport (system calls in poll and send) p50 %d / p99 %d / max %d us; the rest of the work (odometry, command read) '
      'p50 %d / p99 %d / max %d us; whole work p50 %d / p99 %d us' % (
          node['transport_p50_us'], node['transport_p99_us'], node['transport_max_us'], node['other_p50_us'],
          node['other_p99_us'], node['other_max_us'], node['work_p50_us'], node['work_p99_us']))
if sys.argv[4]:
    with open(sys.argv[4], 'w') as out:
        json.dump({'machine': sys.argv[3], 'node': node, 'floor': floor, 'verdicts': verdicts}, out)
        out.write('\n')
PY
