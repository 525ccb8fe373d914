#!/bin/bash
# Prepares what run_in_vm.sh boots: a stock Debian kernel (it has can, can-raw and
# vcan as modules, unlike some sandbox kernels) and a busybox initramfs carrying
# exactly the modules the guest needs. Nothing is installed into /boot: the
# packages are fetched with `apt-get download` and unpacked under the cache dir.
#
#   tools/vcan_vm/prepare.sh          # idempotent; prints the cache dir contents
#
# Env: KIWI_VCAN_VM_CACHE (default /var/tmp/kiwi_vcan_vm), KIWI_VCAN_VM_KERNEL_PKG
# (default: what linux-image-amd64 depends on).
set -euo pipefail
HERE=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
CACHE=${KIWI_VCAN_VM_CACHE:-/var/tmp/kiwi_vcan_vm}
say() { echo "vcan_vm/prepare: $*" >&2; }

ensure_host_tools() {
  local missing=()
  command -v qemu-system-x86_64 >/dev/null || missing+=(qemu-system-x86)
  command -v xz >/dev/null || missing+=(xz-utils)
  [ ${#missing[@]} -eq 0 ] && return 0
  if [ "$(id -u)" -ne 0 ]; then
    say "missing ${missing[*]}; install with: apt-get install -y --no-install-recommends ${missing[*]}"
    return 1
  fi
  say "installing ${missing[*]}"
  apt-get install -y --no-install-recommends "${missing[@]}" >/dev/null 2>&1 ||
    { apt-get update -qq >/dev/null 2>&1 && apt-get install -y --no-install-recommends "${missing[@]}" >/dev/null; }
}

download_package() {  # $1 = package name; leaves exactly one .deb for it in $CACHE/debs
  local package=$1
  ls "$CACHE/debs/${package}"_*.deb >/dev/null 2>&1 && return 0
  (cd "$CACHE/debs" && apt-get download "$package" >/dev/null 2>&1) ||
    { apt-get update -qq >/dev/null 2>&1 && (cd "$CACHE/debs" && apt-get download "$package" >/dev/null); }
}

ensure_host_tools
mkdir -p "$CACHE/debs"
# Two test runs on one machine share the cache: the second waits for the first's
# preparation instead of unpacking over it.
exec 9>"$CACHE/.prepare.lock"
flock 9

# --- kernel ------------------------------------------------------------------
if ! ls "$CACHE"/kernel/boot/vmlinuz-* >/dev/null 2>&1; then
  kernel_package=${KIWI_VCAN_VM_KERNEL_PKG:-}
  if [ -z "$kernel_package" ]; then
    kernel_package=$(apt-cache depends linux-image-amd64 2>/dev/null | awk '/Depends: linux-image-[0-9]/ {print $2; exit}')
    if [ -z "$kernel_package" ]; then
      apt-get update -qq >/dev/null 2>&1 || true
      kernel_package=$(apt-cache depends linux-image-amd64 2>/dev/null | awk '/Depends: linux-image-[0-9]/ {print $2; exit}')
    fi
  fi
  [ -n "$kernel_package" ] || { say "cannot tell which linux-image package to use"; exit 1; }
  say "fetching $kernel_package"
  download_package "$kernel_package"
  rm -rf "$CACHE/kernel.tmp" && mkdir -p "$CACHE/kernel.tmp"
  dpkg-deb -x "$CACHE/debs/${kernel_package}"_*.deb "$CACHE/kernel.tmp"
  rm -rf "$CACHE/kernel" && mv "$CACHE/kernel.tmp" "$CACHE/kernel"
fi
kernel_version=$(basename "$(ls -d "$CACHE"/kernel/lib/modules/*/ | head -1)")
module_dir=$CACHE/kernel/lib/modules/$kernel_version
vmlinuz=$CACHE/kernel/boot/vmlinuz-$kernel_version

# qemu can boot the uncompressed ELF through its PVH entry; under TCG that skips
# the in-guest decompression, several seconds of a ~6 s boot.
if [ ! -s "$CACHE/kernel/vmlinux" ]; then
  xz_offset=$(LC_ALL=C grep -obUaP -m1 '\xfd7zXZ\x00' "$vmlinuz" | head -1 | cut -d: -f1 || true)
  if [ -n "$xz_offset" ]; then
    tail -c +$((xz_offset + 1)) "$vmlinuz" | xz -dc --single-stream > "$CACHE/kernel/vmlinux.tmp" 2>/dev/null || true
    if [ "$(head -c 4 "$CACHE/kernel/vmlinux.tmp" | od -An -tx1 | tr -d ' ')" = 7f454c46 ]; then
      mv "$CACHE/kernel/vmlinux.tmp" "$CACHE/kernel/vmlinux"
    else
      rm -f "$CACHE/kernel/vmlinux.tmp"
    fi
  fi
fi

# --- busybox -------------------------------------------------------------------
if [ ! -x "$CACHE/busybox/bin/busybox" ]; then
  say "fetching busybox-static"
  download_package busybox-static
  rm -rf "$CACHE/busybox" && mkdir -p "$CACHE/busybox"
  dpkg-deb -x "$CACHE"/debs/busybox-static_*.deb "$CACHE/busybox"
fi
busybox=$CACHE/busybox/bin/busybox

# --- initramfs (rebuilt when guest_init.sh or this script changed) ------------------
stamp=$(cat "$HERE/guest_init.sh" "$HERE/prepare.sh" | md5sum | cut -d' ' -f1)-$kernel_version
if [ -s "$CACHE/initramfs.cpio.gz" ] && [ "$(cat "$CACHE/initramfs.stamp" 2>/dev/null)" = "$stamp" ]; then
  exit 0
fi

# Modules in load order, dependencies first (from each .ko's modinfo "depends=").
wanted_modules="virtio_pci 9p 9pnet_virtio overlay can can_raw vcan"
declare -A module_path=() module_seen=()
while IFS= read -r ko; do
  name=$(basename "$ko" .ko); module_path[${name//-/_}]=$ko
done < <(find "$module_dir/kernel" -name '*.ko')
load_order=()
add_module() {
  local name=${1//-/_} dependency
  [ -n "${module_seen[$name]:-}" ] && return 0
  module_seen[$name]=1
  if [ -z "${module_path[$name]:-}" ]; then
    # Built into the kernel: nothing to load.
    grep -q "/${name}.ko\$\|/${name//_/-}.ko\$" "$module_dir/modules.builtin" && return 0
    say "kernel module $name is neither a module nor built in"; exit 1
  fi
  for dependency in $(tr '\0' '\n' < "${module_path[$name]}" | sed -n 's/^depends=//p' | head -1 | tr ',' ' '); do
    add_module "$dependency"
  done
  load_order+=("$name")
}
for module in $wanted_modules; do add_module "$module"; done

root=$CACHE/initramfs.d
rm -rf "$root" && mkdir -p "$root"/{bin,dev,proc,sys,mnt,newroot,modules}
cp "$busybox" "$root/bin/busybox"
for applet in sh mount umount mkdir insmod ip cat echo poweroff sleep chroot hostname dmesg mv sync tr; do
  ln -s busybox "$root/bin/$applet"
done
mknod -m 600 "$root/dev/console" c 5 1
: > "$root/modules/order"
for module in "${load_order[@]}"; do
  cp "${module_path[$module]}" "$root/modules/$module.ko"
  echo "$module" >> "$root/modules/order"
done
cp "$HERE/guest_init.sh" "$root/init" && chmod 755 "$root/init"
(cd "$root" && find . | LC_ALL=C sort | "$busybox" cpio -o -H newc 2>/dev/null | gzip -1 > "$CACHE/initramfs.cpio.gz.tmp")
mv "$CACHE/initramfs.cpio.gz.tmp" "$CACHE/initramfs.cpio.gz"
echo "$stamp" > "$CACHE/initramfs.stamp"
say "kernel $kernel_version, modules: ${load_order[*]}"
