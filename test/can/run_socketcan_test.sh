#!/bin/bash
# run_socketcan_test.sh TEST_BINARY [GTEST_ARGS...]
#
# Runs the SocketCAN gtest where a vcan0 (classical, MTU 16) and a vcan1 (CAN FD, MTU 72) exist:
#  - on this host, if its kernel has vcan (existing vcan0 and vcan1, or ones we can add);
#  - otherwise inside a small qemu VM (tools/vcan_vm/run_in_vm.sh) whose stock
#    kernel has vcan; --gtest_output=xml:PATH's directory is shared read-write
#    so the JUnit XML lands on the host.
# Prints which of the two ran, and exits with the test binary's status. If the VM
# cannot run, this FAILS (status 124/125, and a failing JUnit XML is written when
# one was asked for): SocketCAN is never skipped silently.
set -u
[ $# -ge 1 ] || { echo "usage: $0 TEST_BINARY [GTEST_ARGS...]" >&2; exit 2; }
HERE=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
REPO=$(cd "$HERE/../.." && pwd)
binary=$(realpath -e "$1") || { echo "socketcan test: FAILED: test binary '$1' not found" >&2; exit 2; }
shift
interface=vcan0
fd_interface=vcan1
export KIWI_CAN_TEST_IFACE=$interface KIWI_CAN_TEST_FD_IFACE=$fd_interface

xml_path=
for arg in "$@"; do
  case $arg in --gtest_output=xml:*) xml_path=${arg#--gtest_output=xml:} ;; esac
done
if [ -n "$xml_path" ]; then mkdir -p "$(dirname "$xml_path")"; fi

host_has_vcan() {
  if ip -d link show "$interface" 2>/dev/null | grep -q 'mtu 16 ' &&
     ip -d link show "$interface" 2>/dev/null | grep -q ' vcan ' &&
     ip -d link show "$fd_interface" 2>/dev/null | grep -q 'mtu 72 ' &&
     ip -d link show "$fd_interface" 2>/dev/null | grep -q ' vcan '; then
    ip link set "$interface" up 2>/dev/null || true
    ip link set "$fd_interface" up 2>/dev/null || true
    return 0
  fi
  [ "$(id -u)" -eq 0 ] || return 1
  modprobe vcan 2>/dev/null || true
  ip link add dev "$interface" type vcan 2>/dev/null || return 1
  { ip link set "$interface" mtu 16 && ip link set "$interface" up; } 2>/dev/null || { ip link delete "$interface"; return 1; }
  created_interface=1
  if ! { ip link add dev "$fd_interface" type vcan && ip link set "$fd_interface" mtu 72 &&
         ip link set "$fd_interface" up; } 2>/dev/null; then
    ip link delete "$fd_interface" 2>/dev/null; ip link delete "$interface"; created_interface=0
    return 1
  fi
  return 0
}

write_failure_xml() {  # $1 = message; only when the binary did not write its own
  [ -n "$xml_path" ] && [ ! -s "$xml_path" ] || return 0
  local message=${1//&/&amp;}; message=${message//</&lt;}; message=${message//\"/&quot;}
  cat > "$xml_path" <<XML
<?xml version="1.0" encoding="UTF-8"?>
<testsuites tests="1" failures="1" errors="0" name="socketcan_vcan">
  <testsuite name="SocketCanVcan" tests="1" failures="1" errors="0">
    <testcase name="vcan_environment" classname="SocketCanVcan">
      <failure message="$message" type="environment"/>
    </testcase>
  </testsuite>
</testsuites>
XML
}

created_interface=0
start_s=$SECONDS
if host_has_vcan; then
  "$binary" "$@"
  rc=$?
  [ "$created_interface" = 1 ] && { ip link delete "$interface"; ip link delete "$fd_interface"; } 2>/dev/null
  echo "socketcan test: ran on host $interface (exit $rc, $((SECONDS - start_s)) s)"
  exit $rc
fi

rw_dirs=
[ -n "$xml_path" ] && rw_dirs=$(dirname "$(realpath -m "$xml_path")")
# The VM creates both (vcan's default MTU is 72, CAN FD); the classical one gets MTU 16
# before the test starts.
VM_RW_DIRS=$rw_dirs VM_CAN_INTERFACES="$interface $fd_interface" bash "$REPO/tools/vcan_vm/run_in_vm.sh" \
  /bin/bash -c 'set_mtu() { ip link set "$1" down && ip link set "$1" mtu "$2" && ip link set "$1" up; }
                set_mtu "$1" 16 && set_mtu "$2" 72 || exit 125; shift 2; exec "$@"' \
  mtu_setup "$interface" "$fd_interface" "$binary" "$@"
rc=$?
elapsed_s=$((SECONDS - start_s))
if [ $rc = 124 ] || [ $rc = 125 ]; then
  message="socketcan test: FAILED: the host kernel has no CAN and the qemu VM could not run the test (exit $rc, see vcan_vm messages above); SocketCAN was NOT tested"
  echo "$message" >&2
  write_failure_xml "$message"
  exit $rc
fi
echo "socketcan test: ran inside qemu VM (host kernel has no CAN) (exit $rc, ${elapsed_s} s)"
exit $rc
