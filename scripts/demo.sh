#!/usr/bin/env bash
# The main job: set-up and build (scripts/setup.sh), then the planner demo headless — the
# simulated Ethon robot, kiwi_controller_node, the cluttered room (laser, collisions) and a
# local planner driving the goal sequence of config/demo_goals.yaml (docs/planners.md).
#
#   bash scripts/demo.sh [--planner dwa|nd] [--sim-time [--rtf FACTOR]] [--timeout SECONDS]
#                        [--goals FILE] [--log FILE]
#
# Prints the planner's progress and the final summary (time, distance, slip time,
# collisions, peak wheel speed). Exit status: 0 when the goal sequence completes, 1 when it
# does not (timeout, a node died, interrupted), 2 on bad arguments.
# --sim-time: the simulator publishes /clock (use_sim_time) at FACTOR × real time
# (default 1.0); otherwise everything runs on the wall clock.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/setup.sh"

planner=dwa sim_time=false rtf=1.0 timeout=400 goals="" log=""
usage() { sed -n '5,6p' "${BASH_SOURCE[0]}" | sed 's/^# *//' >&2; exit 2; }
while [ $# -gt 0 ]; do
  case "$1" in
    --planner) planner="${2:-}"; shift 2 ;;
    --sim-time) sim_time=true; shift ;;
    --rtf) rtf="${2:-}"; shift 2 ;;
    --timeout) timeout="${2:-}"; shift 2 ;;
    --goals) goals="${2:-}"; shift 2 ;;
    --log) log="${2:-}"; shift 2 ;;
    -h|--help) usage ;;
    *) echo "demo.sh: unknown argument '$1'" >&2; usage ;;
  esac
done
case "$planner" in dwa|nd) ;; *) echo "demo.sh: --planner must be dwa or nd (got '$planner')" >&2; exit 2 ;; esac

kiwi_setup

# A private ROS master and CAN bus port, so the demo never meets another run's nodes.
port=$(( 20000 + $$ % 10000 ))
export ROS_MASTER_URI="http://127.0.0.1:$port"
export ROS_HOSTNAME=127.0.0.1
bus_port=$(( 33000 + $$ % 1000 ))
[ -n "$log" ] || log="$(mktemp -t kiwi_demo.XXXXXX.log)"
args=(planner:="$planner" can_interface:="udp://239.255.0.1:$bus_port" timeout:="$timeout"
      publish_clock:="$sim_time" real_time_factor:="$rtf")
[ -n "$goals" ] && args+=(goals:="$(readlink -f "$goals")")

echo "demo: planner $planner, $( [ "$sim_time" = true ] && echo "simulated time x$rtf" || echo "real time" ), timeout ${timeout} s, master $ROS_MASTER_URI, bus udp://239.255.0.1:$bus_port"
echo "demo: full log in $log"
# roslaunch's own output goes to the log; the summary node's progress lines are shown.
set +e
roslaunch -p "$port" kiwi_controller demo.launch "${args[@]}" 2>&1 | tee "$log" |
  grep --line-buffered -E '^(planner:|progress:|SUMMARY:)|collision [0-9]|REQUIRED process|FATAL|tip-over'
set -e
summary=$(grep '^SUMMARY:' "$log" | tail -1 || true)
if [ -z "$summary" ]; then
  echo "demo: FAILED — no summary (a node died?); see $log" >&2
  exit 1
fi
case "$summary" in
  *"result completed"*) echo "demo: goal sequence completed"; exit 0 ;;
  *) echo "demo: FAILED — $summary" >&2; exit 1 ;;
esac
