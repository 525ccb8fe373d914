#!/usr/bin/env python3
"""Interoperability check of the amplifier's SDO server, object dictionary and EDS with an
independent CANopen master: PyPI's `canopen` (2.4.x, on python-can) drives one amplifier --
the firmware sources compiled into a shared library (firmware_shim.c) -- through a python-can
bus class. It reads the EDS, uploads strings (segmented) and values, writes 0x1017 and a gain,
provokes an abort, does a forced segmented download, remaps TPDO1/RPDO1 with canopen's own
pdo.save() (CiA 301 procedure), enables the drive through the remapped RPDO1 and decodes the
remapped TPDO1 after a SYNC.

Manual: canopen is not a Debian package, so this is not a registered test.
Usage: PYTHONPATH=<dir with canopen and python-can> python3 firmware/tools/canopen_check.py
Exit 0 = every check passed, 1 = a check failed (the line says which), 2 = setup failed."""
import ctypes
import os
import queue
import struct
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
FIRMWARE = os.path.dirname(HERE)

try:
    import can
    import canopen
except ImportError as e:
    print(f"canopen_check: needs PyPI's canopen and python-can ({e})")
    sys.exit(2)

build = tempfile.mkdtemp(prefix="kiwi_canopen_check_")
lib_path = os.path.join(build, "libfirmware_shim.so")
cc = os.environ.get("CC", "cc")
if subprocess.call([cc, "-shared", "-fPIC", "-O1", "-std=c99", "-I" + os.path.join(FIRMWARE, "include"),
                    os.path.join(HERE, "firmware_shim.c"), os.path.join(FIRMWARE, "src", "kiwi_servo.c"),
                    os.path.join(FIRMWARE, "src", "kiwi_od.c"), "-o", lib_path]) != 0:
    print("canopen_check: compiling the firmware shim failed")
    sys.exit(2)
lib = ctypes.CDLL(lib_path)
lib.shim_new.restype = ctypes.c_void_p
lib.shim_new.argtypes = [ctypes.c_uint8]
lib.shim_send.argtypes = [ctypes.c_void_p, ctypes.c_uint32, ctypes.c_uint8, ctypes.c_char_p]
lib.shim_pop.argtypes = [ctypes.c_void_p, ctypes.POINTER(ctypes.c_uint32), ctypes.POINTER(ctypes.c_uint8),
                         ctypes.c_char_p]
lib.shim_state.argtypes = [ctypes.c_void_p]
amp = lib.shim_new(1)


class FirmwareBus(can.BusABC):
    """Frames to the amplifier go straight into kiwi_servo_on_can_frame; its answers queue up."""

    def __init__(self, **kwargs):
        self.rx = queue.Queue()
        self.log = []
        super().__init__(channel="kiwi_firmware", **kwargs)

    def send(self, msg, timeout=None):
        lib.shim_send(amp, msg.arbitration_id, msg.dlc, bytes(msg.data).ljust(8, b"\0"))
        frame_id, dlc, data = ctypes.c_uint32(), ctypes.c_uint8(), ctypes.create_string_buffer(8)
        while lib.shim_pop(amp, ctypes.byref(frame_id), ctypes.byref(dlc), data):
            m = can.Message(arbitration_id=frame_id.value, data=data.raw[:dlc.value], is_extended_id=False)
            self.log.append(m)
            self.rx.put(m)

    def _recv_internal(self, timeout):
        try:
            return self.rx.get(timeout=timeout if timeout is not None else 0.01), False
        except queue.Empty:
            return None, False


failures = 0


def check(what, got, expected):
    global failures
    ok = got == expected
    failures += 0 if ok else 1
    print(f"{'ok  ' if ok else 'FAIL'} {what}: {got!r}" + ("" if ok else f" (expected {expected!r})"))


bus = FirmwareBus()
network = canopen.Network(bus)
network.notifier = can.Notifier(bus, network.listeners, 0.05)
node = network.add_node(1, os.path.join(FIRMWARE, "kiwi_servo.eds"))
try:
    check("0x1008 device name (segmented upload)", node.sdo["Manufacturer device name"].raw, "kiwi_servo")
    check("0x100A software version", node.sdo["Manufacturer software version"].raw, "kiwi_servo firmware 1.1")
    check("0x1018.1 vendor id", node.sdo["Identity object"]["Vendor-ID"].raw, 0x4B495749)
    check("0x1000 device type", node.sdo["Device type"].raw, 0x00020192)
    node.sdo["Producer heartbeat time"].raw = 50
    check("0x1017 after writing 50", node.sdo["Producer heartbeat time"].raw, 50)
    node.sdo[0x2010][2].raw = 0.125
    check("0x2010.2 velocity kp after writing 0.125", node.sdo[0x2010][2].raw, 0.125)
    try:
        node.sdo["Device type"].raw = 5
        check("write of const 0x1000 aborts", None, 0x06010002)
    except canopen.SdoAbortedError as e:
        check("write of const 0x1000 aborts", e.code, 0x06010002)
    node.sdo.download(0x1014, 0, struct.pack("<I", 0x85), force_segment=True)
    check("0x1014 after a segmented download", node.sdo["COB-ID EMCY"].raw, 0x85)

    node.tpdo.read()
    node.rpdo.read()
    check("default TPDO1", [v.name for v in node.tpdo[1].map],
          ["Position actual value", "Velocity actual value 0.1 rad/s", "Statusword"])
    node.tpdo[1].clear()
    for name in ("Statusword", "Velocity actual value"):  # CiA 402's 0x606C, 32 bits
        node.tpdo[1].add_variable(name)
    node.tpdo[1].enabled = True
    node.tpdo[1].save()
    node.rpdo[1].clear()
    node.rpdo[1].add_variable("Controlword")
    node.rpdo[1].add_variable("Target velocity")
    node.rpdo[1].enabled = True
    node.rpdo[1].save()
    check("0x1A00 after pdo.save()", [node.sdo[0x1A00][k].raw for k in range(3)],
          [2, 0x60410010, 0x606C0020])
    check("0x1600 after pdo.save()", [node.sdo[0x1600][k].raw for k in range(3)], [2, 0x60400010, 0x60FF0020])

    node.nmt.state = "OPERATIONAL"
    for controlword in (0x6, 0x7, 0xF):
        node.rpdo[1]["Controlword"].raw = controlword
        node.rpdo[1]["Target velocity"].raw = 1000
        node.rpdo[1].transmit()
    check("drive state after the remapped RPDO1s (4 = Operation enabled)", lib.shim_state(amp), 4)
    bus.log.clear()
    network.sync.transmit()
    time.sleep(0.2)
    tpdo1 = [m for m in bus.log if m.arbitration_id == 0x181]
    check("TPDO1 frames after one SYNC", len(tpdo1), 1)
    check("statusword decoded by canopen from the remapped TPDO1 (state bits)",
          node.tpdo[1]["Statusword"].raw & 0x6F, 0x27)
finally:
    network.notifier.stop()
print("canopen_check:", "all checks passed" if failures == 0 else f"{failures} check(s) failed")
sys.exit(0 if failures == 0 else 1)
