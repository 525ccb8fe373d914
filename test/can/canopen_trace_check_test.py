#!/usr/bin/env python3
"""The bus-trace decoder (canopen_trace_check.py) on a recorded trace and on broken copies of it.

Usage: canopen_trace_check_test.py --junit FILE

bus_trace_sample.log is kiwi_test_master_bus_run --drive-s 0.6 and kiwi_amplifier_stack on the
userspace UDP bus, logged by python-can's can.logger in candump -L format (the same programs as
the vcan test, with the host's CPU: every check passes; its three 0x1A00:02 downloads carry
0x20040010, the 16-bit velocity the firmware maps since 0x606C became INTEGER32). Each case breaks one thing the
decoder must see (a lost SDO response, a wrong device type, a missing boot-up, half the SYNCs,
lost TPDOs, an interrupted enable, a wrong mapping, an EMCY, a truncated log) and asserts that
exactly the check meant for it fails, with its message. No VM, no bus: runs in a second.
"""
import argparse
import os
import re
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import canopen_trace_check as check  # noqa: E402

SAMPLE = os.path.join(HERE, "bus_trace_sample.log")
CHECK_NAMES = [name for name, _ in check.CHECKS]


def lines():
    with open(SAMPLE) as f:
        return f.read().splitlines()


def drop_first(pattern):
    def mutate(ls):
        k = next(i for i, l in enumerate(ls) if re.search(pattern, l))
        return ls[:k] + ls[k + 1:]
    return mutate


def replace_first(old, new):
    def mutate(ls):
        k = next(i for i, l in enumerate(ls) if old in l)
        return ls[:k] + [ls[k].replace(old, new)] + ls[k + 1:]
    return mutate


def every_other(pattern):
    def mutate(ls):
        out, seen = [], 0
        for l in ls:
            if re.search(pattern, l):
                seen += 1
                if seen % 2 == 0:
                    continue
            out.append(l)
        return out
    return mutate


def drop_matching(pattern, first, count):
    def mutate(ls):
        hits = [i for i, l in enumerate(ls) if re.search(pattern, l)][first:first + count]
        return [l for i, l in enumerate(ls) if i not in hits]
    return mutate


def replace_nth(pattern, n, old, new):
    def mutate(ls):
        k = [i for i, l in enumerate(ls) if re.search(pattern, l)][n]
        return ls[:k] + [ls[k].replace(old, new)] + ls[k + 1:]
    return mutate


def insert_before_last(line):
    def mutate(ls):
        stamp = ls[-2].split(")")[0] + ")"
        return ls[:-1] + [stamp + " vcan0 " + line] + ls[-1:]
    return mutate


SYNC_COUNT_OF_LOG = object()
# (case, mutation, the checks that must fail, a text the first of their messages contains[,
# the decoder's arguments that differ from run_case's])
CASES = [
    ("recorded_trace_passes", lambda ls: ls, [], ""),
    ("lost_sdo_response", drop_first(r" 582#4300100092010200$"), ["sdo_identification", "pdo_mapping",
     "tpdo_per_sync", "rpdo_enable_and_target"], "before the previous was answered"),
    ("device_type_not_cia402", replace_first("581#4300100092010200", "581#4300100091010200"),
     ["sdo_identification", "pdo_mapping", "tpdo_per_sync", "rpdo_enable_and_target"], "low 16 bits 0x0192"),
    ("no_bootup", drop_first(r" 702#00$"), ["boot"], "node 2: first frame"),
    ("half_the_syncs", every_other(r" 080#$"), ["sync_rate", "tpdo_per_sync", "rpdo_enable_and_target"],
     "mean SYNC period"),
    ("lost_tpdo1", drop_matching(r" 183#", 20, 5), ["tpdo_per_sync"], "node 3: 71 TPDO1 for 76 SYNC"),
    ("enable_interrupted", replace_nth(r" 201#0F00", 30, "201#0F00", "201#0700"), ["rpdo_enable_and_target"],
     "0x000F interrupted"),
    ("tpdo1_mapped_32_bit_velocity", replace_first("602#23001A0210000420", "602#23001A0220006C60"),
     ["pdo_mapping", "tpdo_per_sync", "rpdo_enable_and_target"], "node 2: TPDO1 mapped to"),
    ("emcy", insert_before_last("081#1023010000000000"), ["no_emcy"], "1 EMCY frames"),
    ("truncated_log", lambda ls: ls[:-1], ["log"], "no end marker"),
    # --emulated (recorded in a TCG VM): the SYNCs on the master's deadline grid, whose count
    # and skipped deadlines come from its output (SYNC_COUNT_OF_LOG: the log's own count).
    ("emulated_recorded_trace_passes", lambda ls: ls, [], "",
     {"emulated": True, "master_sync_count": SYNC_COUNT_OF_LOG, "master_overruns": 0}),
    ("emulated_skipped_deadlines_not_in_the_log", lambda ls: ls, ["sync_rate"], "off the deadline grid",
     {"emulated": True, "master_sync_count": SYNC_COUNT_OF_LOG, "master_overruns": 50}),
    ("emulated_sync_count_not_the_masters", every_other(r" 080#$"), ["sync_rate", "tpdo_per_sync",
     "rpdo_enable_and_target"], "the master sent", {"emulated": True, "master_sync_count": 76, "master_overruns": 0}),
]


def run_case(mutation, folder, overrides=None):
    path = os.path.join(folder, "candump.log")
    mutated = mutation(lines())
    with open(path, "w") as f:
        f.write("\n".join(mutated) + "\n")
    args = argparse.Namespace(log=path, nodes=[1, 2, 3], sync_period_ms=10.0, heartbeat_ms=50, drive_s=0.6,
                              master_rc=0, stack_rc=0, master_sync_count=None, master_last_line="", emulated=False)
    for key, value in (overrides or {}).items():
        setattr(args, key, sum(1 for l in mutated if re.search(r" 080#$", l)) if value is SYNC_COUNT_OF_LOG else value)
    results, _ = check.run(args)
    return {name: message for name, message, _ in results}


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--junit", required=True)
    args = parser.parse_args()
    results = []
    with tempfile.TemporaryDirectory() as folder:
        for name, mutation, must_fail, text, *overrides in CASES:
            start = time.time()
            try:
                got = run_case(mutation, folder, *overrides)
                failed = [c for c in CHECK_NAMES if got.get(c)]
                message = None
                if sorted(failed) != sorted(must_fail):
                    message = "failed checks %s, expected %s (%s)" % (failed, must_fail,
                                                                      "; ".join("%s: %s" % (c, got[c]) for c in failed))
                elif must_fail and text not in got[must_fail[0]]:
                    message = "%s failed with %r, expected it to say %r" % (must_fail[0], got[must_fail[0]], text)
            except Exception as error:  # a crash of the decoder is a failure of this case
                message = "%s: %s" % (type(error).__name__, error)
            results.append((name, message, time.time() - start))
    check.write_junit(args.junit, results, suite="canopen_trace_check_mutations")
    for name, message, _ in results:
        print("%-32s %s" % (name, "FAILED: " + message if message else "ok"))
    failed = sum(1 for _, m, _ in results if m)
    print("canopen trace check mutations: %d cases, %d failed" % (len(results), failed))
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
