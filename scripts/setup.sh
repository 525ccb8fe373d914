#!/usr/bin/env bash
# Installs what the package needs (Debian 12's own ROS 1 packages), creates a catkin
# workspace outside the source tree and builds the package into it. Idempotent: a second
# run installs nothing and rebuilds incrementally. Sourced by demo.sh and test.sh.
# Usage: bash scripts/setup.sh [CATKIN_MAKE_ARGS...]   (env KIWI_WS: the workspace folder)
set -euo pipefail

KIWI_SRC_DIR="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
# The workspace lives outside the source tree, one per clone (default
# ~/.cache/kiwi_controller_ws/<clone path's checksum>), so two clones never share a build.
kiwi_ws_default="${XDG_CACHE_HOME:-$HOME/.cache}/kiwi_controller_ws/$(printf '%s' "$KIWI_SRC_DIR" | cksum | cut -d' ' -f1)"
KIWI_WS="${KIWI_WS:-$kiwi_ws_default}"
export KIWI_SRC_DIR KIWI_WS

# Debian packages: ROS 1 (Noetic-era, under /usr), Eigen, yaml-cpp, GoogleTest,
# Google Benchmark, the ARM cross compiler for the amplifier firmware.
KIWI_DEBIAN_PACKAGES=(
  build-essential cmake catkin python3-catkin-pkg ros-core-dev ros-message-generation
  libroscpp-dev librosbag-dev libtf2-ros-dev libtf2-geometry-msgs-dev liburdfdom-dev
  libstd-msgs-dev libgeometry-msgs-dev libnav-msgs-dev libsensor-msgs-dev
  libvisualization-msgs-dev libdiagnostic-msgs-dev libdiagnostic-updater-dev
  libros-rosgraph-msgs-dev libtf2-dev librostest-dev
  libactionlib-dev libactionlib-msgs-dev python3-actionlib python3-actionlib-msgs  # NavigateTo action
  libdynamic-reconfigure-config-init-mutex-dev python3-dynamic-reconfigure  # live friction parameters
  python3-rostest python3-rosbag python3-roslaunch rosbash
  python3-geometry-msgs python3-nav-msgs python3-std-msgs python3-sensor-msgs
  python3-visualization-msgs python3-diagnostic-msgs python3-rosgraph-msgs python3-tf2-ros
  python3-yaml python3-numpy python3-matplotlib python3-pil
  rviz python3-rviz xvfb imagemagick  # phase-space display and its screenshot test
  ros-robot-state-publisher           # the wheels' TF from the node's joint_states
  libmrpt-nav-dev                     # the Nearness-Diagram navigator (MRPT 2.5)
  clang libclang-rt-14-dev            # libFuzzer targets (scripts/fuzz.sh)
  catkin-lint                         # scripts/lint.sh (Debian 12's name for catkin_lint)
  libeigen3-dev libyaml-cpp-dev libgtest-dev libbenchmark-dev
  libpng-dev                          # map_server maps' PNG images (src/world)
  gcc-arm-none-eabi libnewlib-arm-none-eabi
  qemu-system-x86 xz-utils cpio  # the SocketCAN test VM (tools/vcan_vm)
  python3-can can-utils python3-pip  # python-can tools on the userspace bus, log2asc; pip for pydeps
)

# PyPI packages for the tests (scripts/pydeps.txt: canopen, pinned by version and hash), kept
# out of Debian's Python: pip --target into $KIWI_PYDEPS, which the tests put on their path.
KIWI_PYDEPS="${KIWI_PYDEPS:-$KIWI_WS/pydeps}"
export KIWI_PYDEPS

kiwi_missing_packages() {
  local pkg
  for pkg in "${KIWI_DEBIAN_PACKAGES[@]}"; do
    dpkg-query -W -f='${Status}' "$pkg" 2>/dev/null | grep -q 'install ok installed' || echo "$pkg"
  done
}

kiwi_install_packages() {
  local missing
  missing=$(kiwi_missing_packages)
  [ -z "$missing" ] && return 0
  echo "setup: installing Debian packages:" $missing >&2
  local sudo=""
  [ "$(id -u)" -ne 0 ] && sudo="sudo"
  $sudo apt-get update -qq
  # shellcheck disable=SC2086
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -q --no-install-recommends $missing >&2
}

kiwi_install_pydeps() {
  local list="$KIWI_SRC_DIR/scripts/pydeps.txt" stamp="$KIWI_PYDEPS/.kiwi_pydeps.sha256" want
  want=$(sha256sum "$list" | cut -d' ' -f1)
  [ "$(cat "$stamp" 2>/dev/null)" = "$want" ] && return 0
  echo "setup: installing scripts/pydeps.txt (PyPI) into $KIWI_PYDEPS" >&2
  rm -rf "$KIWI_PYDEPS"
  /usr/bin/python3 -m pip install --quiet --disable-pip-version-check --no-warn-script-location \
      --root-user-action=ignore --no-deps --require-hashes --target "$KIWI_PYDEPS" -r "$list" >&2
  echo "$want" >"$stamp"
}

kiwi_build() {
  mkdir -p "$KIWI_WS/src"
  local link="$KIWI_WS/src/kiwi_controller"
  if [ "$(readlink -f "$link" 2>/dev/null)" != "$KIWI_SRC_DIR" ]; then
    rm -rf "$link"
    ln -s "$KIWI_SRC_DIR" "$link"
  fi
  [ -f "$KIWI_WS/src/CMakeLists.txt" ] || ln -sf /usr/share/catkin/cmake/toplevel.cmake "$KIWI_WS/src/CMakeLists.txt"
  # The python3 first on PATH may lack the ROS modules: catkin must use Debian's.
  (cd "$KIWI_WS" && catkin_make -DPYTHON_EXECUTABLE=/usr/bin/python3 -DCMAKE_BUILD_TYPE=Release \
      -DKIWI_PYDEPS_DIR="$KIWI_PYDEPS" -j"$(nproc)" "$@" >&2)
}

kiwi_source_workspace() {
  set +u
  # shellcheck disable=SC1091
  source "$KIWI_WS/devel/setup.bash"
  set -u
}

kiwi_setup() {
  kiwi_install_packages
  mkdir -p "$KIWI_WS"
  kiwi_install_pydeps
  kiwi_build "$@"
  kiwi_source_workspace
}

if [ "${BASH_SOURCE[0]}" = "$0" ]; then
  source "$(dirname "${BASH_SOURCE[0]}")/help.sh"
  kiwi_help_if_asked "${BASH_SOURCE[0]}" "$@"
  kiwi_setup "$@"
  echo "setup: workspace ready at $KIWI_WS (source $KIWI_WS/devel/setup.bash)"
fi
