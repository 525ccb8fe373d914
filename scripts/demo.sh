#!/usr/bin/env bash
# The main job: set-up and build (scripts/setup.sh), then the planner demo headless — the
# simulated Ethon robot, kiwi_controller_node, the cluttered room (laser, collisions) and a
# local planner driving the goal sequence of config/demo_goals.yaml (docs/planners.md).
#
# Usage: bash scripts/demo.sh [--planner dwa|nd] [--sim-time [--rtf FACTOR]] [--timeout SECONDS]
#                             [--goals FILE] [--log FILE] [--force-limits true|false]
#
# Prints the planner's progress and the final summary (time, distance, slip time,
# collisions, peak wheel speed). Exit status: 0 when the goal sequence completes, 1 when it
# does not (timeout, a node died, interrupted), 2 on bad arguments.
# --sim-time: the simulator publishes /clock (use_sim_time) at FACTOR × real time
# (default 1.0); otherwise everything runs on the wall clock. --force-limits false: the node
# without its force budget (the old behaviour, for comparison; docs/node.md).
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/help.sh"
kiwi_help_if_asked "${BASH_SOURCE[0]}" "$@"
source "$(dirname "${BASH_SOURCE[0]}")/setup.sh"

planner=dwa sim_time=false rtf=1.0 timeout=400 goals="" log="" force_limits=true
usage() { kiwi_usage "${BASH_SOURCE[0]}" | grep -A1 '^Usage:' >&2; exit 2; }
while [ $# -gt 0 ]; do
  case "$1" in
    --planner) planner="${2:-}"; shift 2 ;;
    --sim-time) sim_time=true; shift ;;
    --rtf) rtf="${2:-}"; shift 2 ;;
    --timeout) timeout="${2:-}"; shift 2 ;;
    --goals) goals="${2:-}"; shift 2 ;;
    --log) log="${2:-}"; shift 2 ;;
    --force-limits) force_limits="${2:-}"; shift 2 ;;
    *) echo "demo.sh: unknown argument '$1'" >&2; usage ;;
  esac
done
case "$planner" in dwa|nd) ;; *) echo "demo.sh: --planner must be dwa or nd (got '$planner')" >&2; exit 2 ;; esac
case "$force_limits" in true|false) ;; *) echo "demo.sh: --force-limits must be true or false (got '$force_limits')" >&2; exit 2 ;; esac

kiwi_setup

# A private ROS master and CAN bus port, so the demo never meets another run's nodes.
port=$(( 20000 + $$ % 10000 ))
export ROS_MASTER_URI="http://127.0.0.1:$port"
export ROS_HOSTNAME=127.0.0.1
bus_port=$(( 33000 + $$ % 1000 ))
[ -n "$log" ] || log="$(mktemp -t kiwi_demo.XXXXXX.log)"
args=(planner:="$planner" can_interface:="udp://239.255.0.1:$bus_port" timeout_s:="$timeout"
      publish_clock:="$sim_time" real_time_factor:="$rtf" force_limits:="$force_limits")
[ -n "$goals" ] && args+=(goals:="$(readlink -f "$goals")")

echo "demo: planner $planner, $( [ "$sim_time" = true ] && echo "simulated time x$rtf" || echo "real time" ), timeout ${timeout} s, master $ROS_MASTER_URI, bus udp://239.255.0.1:$bus_port"
echo "demo: full log in $log"
# roslaunch's own output goes to the log; the summary node's progress lines are shown. After
# its SUMMARY line the summary node stays (exit_after_summary:=false) and this script ends the
# launch with SIGINT, a clean shutdown: roslaunch reports a required node's own exit, even
# with code 0, as "REQUIRED process … has died!". A node that dies early still ends the launch.
args+=(exit_after_summary:=false)
: > "$log"
# A script's background job ignores SIGINT unless told otherwise (env --default-signal).
env --default-signal=INT roslaunch -p "$port" kiwi_controller navigation_demo.launch "${args[@]}" >"$log" 2>&1 &
launch=$!
set +e
tail -n +1 -f --pid="$launch" "$log" |
  grep --line-buffered -E '^(planner:|progress:|SUMMARY:)|collision [0-9]|REQUIRED process|FATAL|tip-over' |
  while IFS= read -r line; do
    printf '%s\n' "$line"
    case "$line" in SUMMARY:*) kill -INT "$launch" 2>/dev/null ;; esac
  done &
shown=$!
# A signal to this script goes on to roslaunch (a trap runs during `wait`, not during a
# foreground pipeline); the launch then ends as on Ctrl-C, with the summary "interrupted".
trap 'kill -INT "$launch" 2>/dev/null' INT TERM
while kill -0 "$launch" 2>/dev/null; do wait "$launch"; done  # a trapped signal ends a wait early
wait "$shown"  # tail ends within a second of roslaunch
set -e
trap - INT TERM
summary=$(grep '^SUMMARY:' "$log" | tail -1 || true)
if [ -z "$summary" ]; then
  echo "demo: FAILED — no summary (a node died?); see $log" >&2
  exit 1
fi
case "$summary" in
  *"result completed"*) echo "demo: goal sequence completed"; exit 0 ;;
  *) echo "demo: FAILED — $summary" >&2; exit 1 ;;
esac
