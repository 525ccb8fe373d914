#!/usr/bin/env bash
# Regenerates the recorded-bag scenarios in test/bags/ (drive, bad_input, servo_fault)
# from test/bags/make_bags.py: cmd_vel at 50 Hz and sim/inject_fault commands, fixed seed,
# exact stamps (docs/faults.md "Recorded bags"). Needs Debian's python3-rosbag.
# Usage: bash scripts/record_bags.sh   (writes test/bags/*.bag)
# Then replay them against the node and the simulator:
#   cd $KIWI_WS && catkin_make run_tests_kiwi_controller_rostest_test_faults_bag_drive.test ...
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/help.sh"
kiwi_help_if_asked "${BASH_SOURCE[0]}" "$@"
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
/usr/bin/python3 "$here/test/bags/make_bags.py" "$here/test/bags"
ls -l "$here"/test/bags/*.bag
