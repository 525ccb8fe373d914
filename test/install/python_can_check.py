#!/usr/bin/python3
"""Install-space check of the python-can interface kiwi_udp (scripts/install_test.sh): python-can
finds it by name through the entry point setup.py installed, the module is the installed one,
and two endpoints on a bus exchange a frame (the sender does not get its own back).
Usage: python_can_check.py INSTALL_PREFIX BUS_URL"""
import os
import sys

import can

install, url = sys.argv[1], sys.argv[2]
backend = can.interfaces.BACKENDS.get("kiwi_udp")
if backend != ("kiwi_controller.can_udp_bus", "KiwiUdpBus"):
    sys.exit("FAILED: python-can interface kiwi_udp: %r (no can.interface entry point installed?)" % (backend,))
a = can.Bus(interface="kiwi_udp", channel=url)
b = can.Bus(interface="kiwi_udp", channel=url)
module = sys.modules[type(a).__module__].__file__
if not os.path.realpath(module).startswith(os.path.realpath(install) + os.sep):
    sys.exit("FAILED: kiwi_udp loaded from %s, not from %s" % (module, install))
print("ok: can.Bus(interface='kiwi_udp') is %s from %s" % (type(a).__name__, module))
a.send(can.Message(arbitration_id=0x701, is_extended_id=False, data=b"\x7f"))
got = b.recv(2.0)
if got is None or got.arbitration_id != 0x701 or bytes(got.data) != b"\x7f":
    sys.exit("FAILED: frame 0x701 [7F] not received by the second endpoint: %r" % (got,))
if a.recv(0.2) is not None:
    sys.exit("FAILED: the sender received its own frame")
a.shutdown()
b.shutdown()
print("ok: 0x701 [7F] from one kiwi_udp endpoint to another on %s" % url)
