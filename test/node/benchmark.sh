#!/bin/bash
# Latency benchmark of kiwi_controller_node (docs/node.md "Benchmark").
# Usage: test/node/benchmark.sh [RATE_HZ] [SECONDS] [RT_PRIORITY]   (defaults 1000 60 80)
# Runs roscore, three firmware amplifiers (kiwi_amplifier_stack) and the node on a private
# UDP bus, publishes cmd_vel at 50 Hz, and prints the node's timing report (start
# lateness vs deadline, the cycle's own work, cmd_vel receipt → its CAN frames written)
# and its resident memory. Needs a built workspace sourced (KIWI_WS/devel/setup.bash).
# ISOLATE=1: the control loop alone on CPU 1 (`loop_cpu 1`), the node's other threads and the
# amplifiers on CPU 0 (taskset).
# FLOOR=1: the same surroundings (roscore, amplifiers, cmd_vel) with kiwi_loop_floor in the
# node's place — the node's schedule with a fixed 15 µs of arithmetic as its work: the
# platform's floor for the jitter and for the spread of a cycle's work.
set -eu
source "$(dirname "$0")/../../scripts/help.sh"
kiwi_help_if_asked "$0" "$@"
rate=${1:-1000}; seconds=${2:-60}; prio=${3:-80}
port=$((31000 + RANDOM % 1000)); ros_port=$((12000 + RANDOM % 1000))
bus="udp://239.255.0.1:$port"
here=$(cd "$(dirname "$0")/../.." && pwd)
bin=$(dirname "$(catkin_find kiwi_controller kiwi_controller_node 2>/dev/null | head -1)")
[ -x "$bin/kiwi_controller_node" ] || { echo "benchmark: build and source the workspace first" >&2; exit 2; }
export ROS_MASTER_URI=http://localhost:$ros_port
out=$(mktemp -d)
roscore -p "$ros_port" > "$out/roscore.log" 2>&1 & core=$!
trap 'kill $core $amps 2>/dev/null; wait 2>/dev/null' EXIT
sleep 3
on_cpu0=(); [ "${ISOLATE:-0}" = 1 ] && on_cpu0=(taskset -c 0)
"${on_cpu0[@]}" "$bin/kiwi_amplifier_stack" "$bus" $((seconds + 10)) 2> "$out/amps.log" & amps=$!
rosparam load "$here/config/controller.yaml" /kiwi_controller
rosparam load "$here/config/ethon.yaml" /kiwi_controller
rosparam set /kiwi_controller/robot/motor/gear_ratio 20.0       # the stack's reference motor
rosparam set /kiwi_controller/robot/motor/speed_constant 0.01
rosparam set /kiwi_controller/can_interface "$bus"
rosparam set /kiwi_controller/control_rate "$rate"
rosparam set /kiwi_controller/realtime_priority "$prio"
rosparam set /kiwi_controller/timing_report_path "$out/timing.json"
[ "${ISOLATE:-0}" = 1 ] && rosparam set /kiwi_controller/loop_cpu 1
"${on_cpu0[@]}" "$bin/kiwi_controller_node" > "$out/node.log" 2>&1 & node=$!
sleep 2
if [ "${FLOOR:-0}" = 1 ]; then
  kill -INT $node; wait $node || true
  rostopic pub -r 50 /cmd_vel geometry_msgs/Twist '{linear: {x: 0.3, y: 0.1}, angular: {z: 0.2}}' > /dev/null 2>&1 & pub=$!
  echo "floor: kiwi_loop_floor $rate $seconds $prio $(rosparam get /kiwi_controller/busy_wait_us) beside the amplifiers and cmd_vel"
  "$bin/kiwi_loop_floor" "$rate" "$seconds" "$prio" "$(rosparam get /kiwi_controller/busy_wait_us)"
  kill $pub
  exit 0
fi
rostopic pub -r 50 /cmd_vel geometry_msgs/Twist '{linear: {x: 0.3, y: 0.1}, angular: {z: 0.2}}' > /dev/null 2>&1 & pub=$!
sleep "$seconds"
rss_kB=$(awk '/VmRSS/ {print $2}' /proc/$node/status)
kill $pub; kill -INT $node; wait $node || true
echo "rate ${rate} Hz, ${seconds} s, realtime_priority ${prio}, RSS at the end ${rss_kB} kB"
cat "$out/timing.json"
