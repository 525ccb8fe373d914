#!/bin/sh
# PID 1 of the vcan test VM (busybox sh from the initramfs built by prepare.sh).
# 9p shares from run_in_vm.sh:
#   hostroot  the host's / , read-only; lower layer of an overlay whose upper
#             layer is guest RAM, so programs may write anywhere, nothing persists
#   io        the per-run dir: vm.conf and cmd.sh in; stdout, stderr, rc out
#   rw0..     host dirs shared read-write, mounted at their host paths
export PATH=/bin
mount -t proc proc /proc
mount -t sysfs sysfs /sys
mount -t devtmpfs devtmpfs /dev
exec </dev/null >/dev/console 2>&1
log() { echo "[kiwi-vcan-vm] $*"; }
halt_now() { sync; poweroff -f; sleep 5; echo o > /proc/sysrq-trigger; }
fatal() { log "FATAL: $*"; [ -d /mnt/io ] && echo "$*" > /mnt/io/fatal; halt_now; }

dmesg -n 1
for module in $(cat /modules/order); do
  insmod "/modules/$module.ko" || log "insmod $module failed"
done

p9="trans=virtio,version=9p2000.L,msize=262144"
mkdir -p /mnt/io /mnt/host /mnt/ram
mount -t 9p -o "$p9" io /mnt/io || fatal "cannot mount the io share"
. /mnt/io/vm.conf || fatal "cannot read vm.conf"
: > /mnt/io/booted

mount -t 9p -o "$p9,ro,cache=loose" hostroot /mnt/host || fatal "cannot mount the host root"
mount -t tmpfs -o mode=755 ram /mnt/ram && mkdir -p /mnt/ram/upper /mnt/ram/work
mount -t overlay -o lowerdir=/mnt/host,upperdir=/mnt/ram/upper,workdir=/mnt/ram/work overlay /newroot ||
  fatal "cannot mount the overlay root"
root=/newroot
mount -t proc proc $root/proc
mount -t sysfs sysfs $root/sys
mount -t devtmpfs devtmpfs $root/dev
mkdir -p $root/dev/pts $root/dev/shm
mount -t devpts -o newinstance,ptmxmode=0666 devpts $root/dev/pts
mount -t tmpfs -o mode=1777 shm $root/dev/shm
mount -t tmpfs -o mode=755 run $root/run
mkdir -p "$root$VM_IO_DIR" && mount --bind /mnt/io "$root$VM_IO_DIR" || fatal "cannot bind the io dir"
index=0
while [ "$index" -lt "$VM_RW_COUNT" ]; do
  eval "path=\$VM_RW_$index"
  mkdir -p "$root$path" && mount -t 9p -o "$p9" "rw$index" "$root$path" || fatal "cannot mount rw share $path"
  index=$((index + 1))
done

hostname kiwi-vcan-vm
ip link set lo up
for interface in $VM_CAN_INTERFACES; do
  ip link add dev "$interface" type vcan && ip link set "$interface" up || fatal "cannot create $interface"
done

log "running command"
chroot $root /bin/bash "$VM_IO_DIR/cmd.sh" >/mnt/io/stdout 2>/mnt/io/stderr </dev/null
echo $? > /mnt/io/rc.tmp && mv /mnt/io/rc.tmp /mnt/io/rc
halt_now
