#!/bin/bash
# canplayer_replay.sh LOG OUT
#
# Replays the candump-format LOG with can-utils' canplayer onto vcan0 and writes what
# `candump -L vcan0` saw meanwhile to OUT (test/can/kiwi_udp_bus_test.py: a python-can log
# from the userspace bus, replayed on SocketCAN). Where vcan0 exists: on this host if its
# kernel has vcan, else inside the qemu VM of tools/vcan_vm (OUT's folder shared
# read-write). Prints where it ran; exits with the replay's status (124/125: the VM timed
# out or could not run; never a silent skip).
set -u
[ $# -eq 2 ] || { echo "usage: $0 LOG OUT" >&2; exit 2; }
HERE=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
REPO=$(cd "$HERE/../.." && pwd)
log=$(realpath -e "$1") || { echo "canplayer replay: FAILED: no log '$1'" >&2; exit 2; }
out=$(realpath -m "$2")

if [ "${KIWI_IN_VCAN_VM:-0}" = 1 ] || ip -d link show vcan0 2>/dev/null | grep -q ' vcan '; then
  ip link set vcan0 up 2>/dev/null || true
  candump -L vcan0 >"$out" &
  dump=$!
  sleep 0.5                      # candump's socket is bound
  canplayer -I "$log"
  rc=$?
  sleep 0.5                      # the last frames are dumped
  kill "$dump" 2>/dev/null
  wait "$dump" 2>/dev/null
  [ "${KIWI_IN_VCAN_VM:-0}" = 1 ] || echo "canplayer replay: ran on host vcan0"
  exit "$rc"
fi
VM_RW_DIRS=$(dirname "$out") bash "$REPO/tools/vcan_vm/run_in_vm.sh" bash "$HERE/canplayer_replay.sh" "$log" "$out"
rc=$?
if [ "$rc" -eq 124 ] || [ "$rc" -eq 125 ]; then
  echo "canplayer replay: FAILED: the vcan VM did not run (exit $rc); canplayer was NOT tested"
else
  echo "canplayer replay: ran inside qemu VM (host kernel has no CAN)"
fi
exit "$rc"
