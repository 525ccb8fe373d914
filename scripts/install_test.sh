#!/usr/bin/env bash
# The install space as a robot gets it. Copies the checkout into a clean workspace
# ($KIWI_INSTALL_WS, default $KIWI_WS/install_ws), runs `catkin_make install` there (tests
# off) in an environment without the devel space, deletes the copied sources, build and
# devel space, and then runs everything from install/setup.bash alone:
#   files      every program built is installed, with the launch files, config, messages
#   libraries  every installed ELF resolves its libraries, from install/lib, with and without
#              LD_LIBRARY_PATH (RUNPATH); no RPATH or data path into the deleted trees
#   launch     every installed launch file loads and finds its nodes in the install space
#   python_can python-can finds the interface kiwi_udp (installed entry point and module) and
#              two endpoints exchange a frame (test/install/python_can_check.py)
#   design     kiwi_design report on the installed config (exit 0, Ψ_v = 0.805995977) and
#              plot through the installed script (9 PNGs)
#   tools      kiwi_core_bench, kiwi_planner_bench, kiwi_slip_test with their default config
#   sim        simulated_robot.launch: limits, operation enabled, odom moves under cmd_vel
#              (test/install/sim_drive_check.py)
#   demo_dwa, demo_nd  navigation_demo.launch with test/install/demo_goals.yaml ends by itself
#              with "result completed" after at least the goals' straight-line distance
# Writes one JUnit test case per check into $1/install-space.xml (default: the catkin test
# results), which catkin_test_results counts. Exit status 0 when all pass.
# Usage: bash scripts/install_test.sh [RESULTS_DIR]   (env KIWI_WS, KIWI_INSTALL_WS)
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
source "$here/help.sh"
kiwi_help_if_asked "${BASH_SOURCE[0]}" "$@"
source "$here/setup.sh"   # KIWI_SRC_DIR, KIWI_WS
source "$here/junit.sh"
results="${1:-$KIWI_WS/build/test_results/kiwi_controller}"
ws="${KIWI_INSTALL_WS:-$KIWI_WS/install_ws}"
install="$ws/install"
checks="$KIWI_SRC_DIR/test/install"
work="$ws/work"
test_start=$(date +%s)

rm -rf "$ws"
mkdir -p "$ws/src/kiwi_controller" "$work" "$results"
junit_begin install

# Runs "$@" in an environment of the base system plus, with --install, install/setup.bash
# only (no devel space, nothing of the calling shell). A compiler cache is passed through.
# --exec: replaces the calling (sub)shell, so that "clean_env --exec ... &" gives $! = the
# program's own process id.
clean_env() {
  local source_install=false exec=""
  [ "$1" = --exec ] && { exec=exec; shift; }
  [ "$1" = --install ] && { source_install=true; shift; }
  local vars=(HOME="$HOME" PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin
              LANG=C.UTF-8 ROS_HOME="$ws/ros_home" ROS_LOG_DIR="$ws/ros_log")
  local v
  for v in CCACHE_DIR CCACHE_BASEDIR CCACHE_MAXSIZE CMAKE_C_COMPILER_LAUNCHER CMAKE_CXX_COMPILER_LAUNCHER \
           ROS_MASTER_URI ROS_HOSTNAME; do
    [ -n "${!v:-}" ] && vars+=("$v=${!v}")
  done
  if $source_install; then
    $exec env -i "${vars[@]}" bash -c 'source "$0/setup.bash" && exec "$@"' "$install" "$@"
  else
    $exec env -i "${vars[@]}" "$@"
  fi
}

# check NAME COMMAND...: a test case from the command's exit status, run in a subshell with
# errexit (a function called as a condition would run without it); its output goes to
# $work/NAME.log, and its lines starting with "ok:" or "FAILED:" are shown.
failed=0
check() {
  local name=$1 start status
  shift
  start=$(date +%s)
  set +e
  (set -e; "$@") >"$work/$name.log" 2>&1
  status=$?
  set -e
  grep -E '^(ok|FAILED):' "$work/$name.log" | sed "s/^/install: $name: /" || true
  if [ "$status" -eq 0 ]; then
    echo "install: $name passed ($(( $(date +%s) - start )) s)"
    junit_case "$name" $(( $(date +%s) - start ))
  else
    failed=1
    echo "install: $name FAILED (exit $status; log $work/$name.log):"
    grep -vE '^(ok|FAILED):' "$work/$name.log" | tail -15 || true
    junit_case "$name" $(( $(date +%s) - start )) \
      "$(grep -E '^FAILED:' "$work/$name.log" | head -3 | tr '\n' ' ')exit $status, see $work/$name.log"
  fi
}

# fail MESSAGE: the check's failure line, and a non-zero status.
fail() {
  echo "FAILED: $*"
  return 1
}

finish() {
  junit_end "$results/install-space.xml"
  echo "install: $(( $(date +%s) - test_start )) s in all"
  exit "$failed"
}

# --- build ---------------------------------------------------------------------------------
# The tracked and new (not ignored) files of the checkout, as a clone would have them.
copy_sources() {
  if git -C "$KIWI_SRC_DIR" rev-parse --git-dir >/dev/null 2>&1; then
    (cd "$KIWI_SRC_DIR" && git ls-files -z --cached --others --exclude-standard |
       tar --null --files-from=- --ignore-failed-read -cf -) | tar -xf - -C "$ws/src/kiwi_controller"
  else
    (cd "$KIWI_SRC_DIR" && tar --exclude=.git -cf - .) | tar -xf - -C "$ws/src/kiwi_controller"
  fi
  ln -s /usr/share/catkin/cmake/toplevel.cmake "$ws/src/CMakeLists.txt"
}

build() {
  copy_sources
  (cd "$ws" && clean_env catkin_make install -DPYTHON_EXECUTABLE=/usr/bin/python3 -DCMAKE_BUILD_TYPE=Release \
      -DCATKIN_ENABLE_TESTING=OFF -j"$(nproc)")
  # What was built and what the package has, before the trees go: each must be installed.
  find "$ws/devel/lib/kiwi_controller" -maxdepth 1 -type f -perm -u+x -printf '%f\n' | sort >"$work/built_programs.txt"
  local dir
  for dir in config launch msg; do
    (cd "$ws/src/kiwi_controller/$dir" && find . -type f -printf '%P\n' | sort) >"$work/$dir.txt"
  done
  rm -rf "$ws/src" "$ws/build" "$ws/devel"
  echo "ok: built and installed $(wc -l <"$work/built_programs.txt") programs; sources, build and devel space deleted"
}
check build build
[ "$failed" -eq 0 ] || finish  # nothing to run from

# --- what is installed ---------------------------------------------------------------------
files() {
  local share="$install/share/kiwi_controller" missing=() entry dir out
  while read -r entry; do
    [ -x "$install/lib/kiwi_controller/$entry" ] || missing+=("lib/kiwi_controller/$entry")
  done <"$work/built_programs.txt"
  for dir in config launch msg; do
    while read -r entry; do
      [ -f "$share/$dir/$entry" ] || missing+=("share/kiwi_controller/$dir/$entry")
    done <"$work/$dir.txt"
  done
  [ -f "$install/include/kiwi_protocol/kiwi_canopen.h" ] || missing+=(include/kiwi_protocol/kiwi_canopen.h)
  [ ${#missing[@]} -eq 0 ] || fail "not installed: ${missing[*]}"
  echo "ok: $(wc -l <"$work/built_programs.txt") programs, $(cat "$work"/{config,launch,msg}.txt | wc -l) config, launch and msg files installed"
  clean_env --install /usr/bin/python3 -c 'from kiwi_controller.msg import HalfSpace, Limits, TipOver, WheelSlip, WheelStates'
  echo "ok: the messages import in Python"
  out=$(clean_env --install rosmsg show kiwi_controller/Limits)
  grep -q 'geometry_msgs/Vector3 limited_twist' <<<"$out" || fail "rosmsg show kiwi_controller/Limits: no limited_twist"
  echo "ok: rosmsg shows kiwi_controller/Limits"
}
check files files

is_elf() {
  [ "$(head -c 4 "$1" | od -An -tx1 | tr -d ' \n')" = 7f454c46 ]
}

libraries() {
  local elf how out line bad=0 programs=0
  for elf in "$install"/lib/kiwi_controller/* "$install"/lib/libkiwi_*.so; do
    is_elf "$elf" || continue
    programs=$((programs + 1))
    # With install/setup.bash (LD_LIBRARY_PATH) and without it (RUNPATH alone).
    for how in --install --plain; do
      if [ "$how" = --install ]; then out=$(clean_env --install ldd "$elf"); else out=$(clean_env ldd "$elf"); fi
      if grep -q 'not found' <<<"$out"; then
        echo "FAILED: $elf ($how): $(grep 'not found' <<<"$out" | tr -s ' \t\n' ' ')"; bad=1
      fi
      while read -r line; do
        case "$line" in "$install"/lib/*) ;; *) echo "FAILED: $elf ($how) loads $line, not from $install/lib"; bad=1 ;; esac
      done < <(grep -oE '/[^ ]*/libkiwi_[a-z_]+\.so' <<<"$out" || true)
    done
    line=$(readelf -d "$elf" | grep -E 'RPATH|RUNPATH' || true)
    case "$line" in *"$ws/"*|*"$KIWI_SRC_DIR"*) echo "FAILED: $elf: $line"; bad=1 ;; esac
  done
  # A compiled-in data path into the deleted trees (source file names in log locations are
  # fine, and so is where Python compiled its .pyc from).
  if grep -rlaE --exclude='*.pyc' "$ws/(build|devel)/|$ws/src/kiwi_controller/(config|launch|scripts)/" "$install" \
       >"$work/stale_paths.txt"; then
    echo "FAILED: paths into the deleted trees in: $(tr '\n' ' ' <"$work/stale_paths.txt")"; bad=1
  fi
  [ "$bad" -eq 0 ] || return 1
  echo "ok: $programs programs and libraries load theirs from $install/lib, with and without LD_LIBRARY_PATH"
}
check libraries libraries

check launch clean_env --install /usr/bin/python3 "$checks/check_launch_files.py" "$install" \
  "$install"/share/kiwi_controller/launch/*.launch

# The python-can interface kiwi_udp, found by name from install/setup.bash alone.
check python_can clean_env --install /usr/bin/python3 "$checks/python_can_check.py" "$install" \
  "udp://239.255.0.1:$(( 35000 + $$ % 1000 ))"

# --- the tools, from the install space -----------------------------------------------------
config="$install/share/kiwi_controller/config/ethon.yaml"
design() {
  local out pngs f
  out=$(clean_env --install rosrun kiwi_controller kiwi_design report --config "$config")
  /usr/bin/python3 -c '
import json, sys
psi = json.loads(sys.argv[1])["psi_velocity"]
if abs(psi - 0.805995977) > 1e-9:
    sys.exit("FAILED: kiwi_design report: psi_velocity %r, expected 0.805995977" % psi)
print("ok: kiwi_design report: exit 0, psi_velocity %.9f" % psi)' "$out"
  (cd "$work" && clean_env --install rosrun kiwi_controller kiwi_design plot --config "$config" --out "$work/plot")
  pngs=0
  for f in "$work"/plot/*.png; do
    [ "$(head -c 8 "$f" | od -An -tx1 | tr -d ' \n')" = 89504e470d0a1a0a ] && pngs=$((pngs + 1))
  done
  [ "$pngs" -eq 9 ] || fail "kiwi_design plot wrote $pngs PNG files, expected 9"
  echo "ok: kiwi_design plot: 9 PNG files, drawn by the installed kiwi_design_plot.py"
}
check design design

tools() {
  local out
  cd "$work"  # not the package: the defaults must come from the install space
  out=$(clean_env --install rosrun kiwi_controller kiwi_core_bench --benchmark_filter=LimiterStep_Feasible \
          --benchmark_min_time=0.01 2>&1)
  grep -q '^BM_LimiterStep_Feasible ' <<<"$out" || fail "kiwi_core_bench: no BM_LimiterStep_Feasible result"
  echo "ok: kiwi_core_bench ran on the installed config/ethon.yaml"
  out=$(clean_env --install rosrun kiwi_controller kiwi_planner_bench --sequences 1 --goals 1 --planner dwa)
  grep -qE '^\| phase +\| +1 / 1 ' <<<"$out" || fail "kiwi_planner_bench: the phase-limits sequence is not 1 / 1"
  echo "ok: kiwi_planner_bench: 1 of 1 sequences in the installed robot and world"
  out=$(clean_env --install rosrun kiwi_controller kiwi_slip_test --step-deg 120 --csv "$work/slip.csv")
  grep -q '| core slip space' <<<"$out" || fail "kiwi_slip_test: no core slip space row"
  echo "ok: kiwi_slip_test compared the installed robot's slip space"
}
check tools tools

# --- the launch files, running -------------------------------------------------------------
# A private ROS master and CAN bus port per run, so no other run's nodes are met.
master_port=$(( 21000 + $$ % 9000 ))
bus="udp://239.255.0.1:$(( 34000 + $$ % 1000 ))"
export ROS_MASTER_URI="http://127.0.0.1:$master_port" ROS_HOSTNAME=127.0.0.1

# stop PID: roslaunch's own shutdown (SIGTERM: a background job ignores SIGINT), then SIGKILL
# if it is still there after 30 s.
stop() {
  local pid=$1 i
  kill -TERM "$pid" 2>/dev/null || true
  for i in $(seq 30); do kill -0 "$pid" 2>/dev/null || break; sleep 1; done
  kill -KILL "$pid" 2>/dev/null || true
  wait "$pid" 2>/dev/null || true
}

sim() {
  clean_env --exec --install roslaunch -p "$master_port" kiwi_controller simulated_robot.launch can_interface:="$bus" \
    >"$work/sim_launch.log" 2>&1 &
  sim_launch=$!
  trap 'stop "$sim_launch"' EXIT  # when this check's subshell ends, however it ends
  local status=0
  clean_env --install timeout 90 /usr/bin/python3 "$checks/sim_drive_check.py" || status=$?
  return "$status"
}
check sim sim

demo() {
  local planner=$1 summary
  # The summary node gives up after 240 s of ROS time, before the outer timeout.
  clean_env --install timeout 300 roslaunch -p "$master_port" kiwi_controller navigation_demo.launch planner:="$planner" \
    goals:="$checks/demo_goals.yaml" can_interface:="$bus" timeout_s:=240 >"$work/demo_$planner.launch.log" 2>&1 || true
  summary=$(grep '^SUMMARY:' "$work/demo_$planner.launch.log" | tail -1 || true)
  [ -n "$summary" ] || fail "navigation_demo.launch planner:=$planner printed no SUMMARY (log $work/demo_$planner.launch.log)"
  echo "$summary"
  /usr/bin/python3 -c '
import re, sys
summary = sys.argv[1]
distance = float(re.search(r"distance ([0-9.]+) m", summary).group(1))
completed = "result completed" in summary
# The goals straight lines add up to 6.77 m; each goal may end 0.15 m short (goal tolerance).
ok = completed and distance >= 6.77 - 2 * 0.15
print("%s: result %s after %.2f m (>= 6.47 m)" % ("ok" if ok else "FAILED", "completed" if completed else "not completed", distance))
sys.exit(0 if ok else 1)' "$summary"
}
check demo_dwa demo dwa
check demo_nd demo nd

finish
