#!/usr/bin/env bash
# Regenerates the README/docs images in docs/images/ from the built workspace:
#   the design-tool plots (kiwi_design plot on config/ethon.yaml), an rviz screenshot of
#   the live stack (test/phase_space/sim_rviz_test.py's own run: Xvfb, simulated_robot.launch rviz:=true —
#   kiwi_sim, kiwi_controller_node, robot_state_publisher, rviz with config/kiwi.rviz — with
#   the robot driving a circle under cmd_vel), and one of the navigation demo
#   (test/phase_space/demo_rviz_screenshot.py: navigation_demo.launch rviz:=true, config/demo.rviz,
#   after 25 s of the goal sequence) as docs/images/navigation_demo_rviz.png, and the mobile
#   manipulator's pair (test/phase_space/mobile_manipulator_screenshot.py: mobile_manipulator.launch
#   rviz:=true, the arm held folded / stretched to the right, 5 kg in the gripper, driving 0.3 m/s)
#   as docs/images/mobile_manipulator_phase_space_{in,out}.png, and one run across the wet patch
#   (scripts/slip_plot.py on kiwi_slip_route's lockstep route: mu in use, slip per wheel, speed) as
#   docs/images/slip_patch.png (alone: /usr/bin/python3 scripts/slip_plot.py --run
#   devel/lib/kiwi_controller/kiwi_slip_route docs/images/slip_patch.png).
# Usage: bash scripts/make_images.sh
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/help.sh"
kiwi_help_if_asked "${BASH_SOURCE[0]}" "$@"

source "$(dirname "${BASH_SOURCE[0]}")/setup.sh"
kiwi_setup   # packages, workspace ($KIWI_WS), build
bin="$KIWI_WS/devel/lib/kiwi_controller"
out="$KIWI_SRC_DIR/docs/images"
mkdir -p "$out"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT

"$bin/kiwi_design" plot --config "$KIWI_SRC_DIR/config/ethon.yaml" --out "$work/plots" >/dev/null
cp "$work/plots/section_all.png" "$out/ethon_section_all.png"
cp "$work/plots/psi_vs_cog_height.png" "$out/ethon_psi_vs_cog_height.png"
cp "$work/plots/acceleration_spaces_3d.png" "$out/ethon_acceleration_spaces_3d.png"
/usr/bin/python3 "$KIWI_SRC_DIR/scripts/slip_plot.py" --run "$bin/kiwi_slip_route" "$out/slip_patch.png" >/dev/null

set +u
# shellcheck disable=SC1091
source "$KIWI_WS/devel/setup.bash"
set -u
/usr/bin/python3 "$KIWI_SRC_DIR/test/phase_space/sim_rviz_test.py" --junit "$work/rviz.xml" \
  --screenshot "$work/rviz.png" >/dev/null
# 256 colours keep the screenshot small (the meshes are smooth gradients).
/usr/bin/convert "$work/rviz.png" -colors 256 "PNG8:$out/rviz_phase_space.png"
/usr/bin/python3 "$KIWI_SRC_DIR/test/phase_space/demo_rviz_screenshot.py" --screenshot "$work/navigation.png" --drive-s 25
/usr/bin/convert "$work/navigation.png" -colors 256 "PNG8:$out/navigation_demo_rviz.png"
/usr/bin/python3 "$KIWI_SRC_DIR/test/phase_space/mobile_manipulator_screenshot.py" --out-dir "$work"
for pose in in out; do
  /usr/bin/convert "$work/mobile_manipulator_phase_space_$pose.png" -colors 256 \
    "PNG8:$out/mobile_manipulator_phase_space_$pose.png"
done
ls -l "$out"
