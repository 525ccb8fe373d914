#!/bin/bash
# run_in_vm.sh CMD [ARGS...]
#
# Runs CMD where SocketCAN exists: boots a throw-away qemu VM with a stock Debian
# kernel, creates vcan0 there, and runs CMD chrooted into this machine's root
# filesystem (shared read-only with a RAM overlay), in the current directory and
# with the current environment. Host-built binaries run unchanged.
# CMD's stdout/stderr are printed after the VM has powered off.
#
# Exit status: CMD's own; 124 if the VM timed out; 125 if the VM could not be
# prepared or booted, or ended without a status (diagnostics on stderr).
#
# Env:
#   VM_RW_DIRS=dir1:dir2   host dirs the command may write to (writes persist);
#                          everything else written in the VM is discarded
#   VM_CAN_INTERFACES      vcan interfaces to create (default "vcan0")
#   VM_TIMEOUT_S=300       seconds before the VM is killed, boot included
#   VM_MEM=1G VM_CPUS=<nproc>
#   VM_ACCEL=auto|kvm|tcg  auto: KVM when /dev/kvm is a regular Intel/AMD KVM
#                          (not the PVM flavour, which cannot boot stock kernels)
#   KIWI_VCAN_VM_CACHE     where prepare.sh keeps kernel and initramfs
# Inside the VM: KIWI_IN_VCAN_VM=1.
set -u
HERE=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
CACHE=${KIWI_VCAN_VM_CACHE:-/var/tmp/kiwi_vcan_vm}
say() { echo "vcan_vm: $*" >&2; }
[ $# -ge 1 ] || { echo "usage: $0 CMD [ARGS...]" >&2; exit 2; }

bash "$HERE/prepare.sh" || { say "preparing the VM failed"; exit 125; }
qemu=$(command -v qemu-system-x86_64) || { say "qemu-system-x86_64 not found"; exit 125; }

mkdir -p "$CACHE/runs"
io_dir=$(mktemp -d "$CACHE/runs/run.XXXXXX") || exit 125
qemu_pid=
cleanup() {
  if [ -n "$qemu_pid" ]; then kill "$qemu_pid" 2>/dev/null; wait "$qemu_pid" 2>/dev/null; fi
  rm -rf "$io_dir"
}
trap cleanup EXIT
trap 'exit 130' INT
trap 'exit 143' TERM

quote_for_busybox() { local s=${1//\'/\'\\\'\'}; printf "'%s'" "$s"; }

# The script the guest runs with the host's bash inside the chroot.
{
  echo 'export PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin'
  for name in $(compgen -e); do
    case $name in PWD|OLDPWD|SHLVL|_|PATH|SSH_*|DISPLAY|XDG_RUNTIME_DIR|DBUS_SESSION_BUS_ADDRESS) continue ;; esac
    printf 'export %s=%q\n' "$name" "${!name}"
  done
  echo 'export KIWI_IN_VCAN_VM=1'
  printf 'cd %q 2>/dev/null || cd /\n' "$PWD"
  printf 'exec'; printf ' %q' "$@"; echo
} > "$io_dir/cmd.sh"

shares=(-virtfs "local,path=/,mount_tag=hostroot,security_model=none,readonly=on,multidevs=remap"
        -virtfs "local,path=$io_dir,mount_tag=io,security_model=none")
config="VM_IO_DIR=$(quote_for_busybox "$io_dir")
VM_CAN_INTERFACES=$(quote_for_busybox "${VM_CAN_INTERFACES-vcan0}")
"
rw_count=0
IFS=: read -r -a rw_dirs <<< "${VM_RW_DIRS:-}"
for dir in "${rw_dirs[@]}"; do
  [ -n "$dir" ] || continue
  dir=$(realpath -e "$dir") || { say "VM_RW_DIRS: '$dir' does not exist"; exit 125; }
  case $dir in *,*) say "VM_RW_DIRS: a comma in '$dir' cannot be passed to qemu -virtfs"; exit 125 ;; esac
  config+="VM_RW_$rw_count=$(quote_for_busybox "$dir")
"
  shares+=(-virtfs "local,path=$dir,mount_tag=rw$rw_count,security_model=none,multidevs=remap")
  rw_count=$((rw_count + 1))
done
config+="VM_RW_COUNT=$rw_count
"
printf '%s' "$config" > "$io_dir/vm.conf"

accel=${VM_ACCEL:-auto}
if [ "$accel" = auto ]; then
  accel=tcg
  if [ -r /dev/kvm ] && [ -w /dev/kvm ] && { [ -d /sys/module/kvm_intel ] || [ -d /sys/module/kvm_amd ]; }; then
    accel=kvm
  fi
fi
if [ "$accel" = kvm ]; then accel_args=(-accel kvm -cpu host); else accel_args=(-accel tcg,thread=multi -cpu max); fi

kernel=$CACHE/kernel/vmlinux
[ -s "$kernel" ] || kernel=$(ls "$CACHE"/kernel/boot/vmlinuz-* | head -1)
firmware_args=()
[ -f /usr/share/qemu/qboot.rom ] && firmware_args=(-bios /usr/share/qemu/qboot.rom)  # boots faster than SeaBIOS
timeout_s=${VM_TIMEOUT_S:-300}

timeout -k 5 "$timeout_s" "$qemu" -nodefaults -no-user-config -display none -monitor none \
  -machine pc "${accel_args[@]}" -m "${VM_MEM:-1G}" -smp "${VM_CPUS:-$(nproc)}" -no-reboot \
  -serial "file:$io_dir/console.log" "${firmware_args[@]}" \
  -kernel "$kernel" -initrd "$CACHE/initramfs.cpio.gz" \
  -append "console=ttyS0 panic=-1 rdinit=/init quiet loglevel=1" \
  "${shares[@]}" </dev/null >"$io_dir/qemu.log" 2>&1 &
qemu_pid=$!
wait "$qemu_pid"; qemu_rc=$?
qemu_pid=

[ -f "$io_dir/stdout" ] && cat "$io_dir/stdout"
[ -f "$io_dir/stderr" ] && cat "$io_dir/stderr" >&2
if [ -f "$io_dir/rc" ]; then exit "$(cat "$io_dir/rc")"; fi
{
  [ -f "$io_dir/fatal" ] && echo "vcan_vm: guest setup failed: $(cat "$io_dir/fatal")"
  echo "vcan_vm: qemu exit status $qemu_rc ($accel); qemu log:"; cat "$io_dir/qemu.log"
  echo "vcan_vm: guest console (last 60 lines):"; tr -d '\r' < "$io_dir/console.log" 2>/dev/null | tail -n 60
} >&2
if [ "$qemu_rc" = 124 ]; then say "VM timed out after ${timeout_s}s"; exit 124; fi
say "VM ended without a command exit status"
exit 125
