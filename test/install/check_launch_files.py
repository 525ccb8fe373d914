#!/usr/bin/env python3
"""Every installed launch file loads and finds what it starts (scripts/install_test.sh).

Usage: check_launch_files.py INSTALL_PREFIX LAUNCH_FILE...
For each file, roslaunch's own check (the roslaunch-check of rostest): it parses with its
default arguments, every package it names is found and every node type exists; then each
kiwi_controller node type must resolve inside INSTALL_PREFIX. One line per file; exit
status 0 when all pass.
"""
import os
import sys

import roslaunch.depends
import roslaunch.rlutil
import roslib.packages
import rospkg


def package_nodes(launch_file, package):
    _, file_deps, _ = roslaunch.depends.roslaunch_deps([launch_file])
    return sorted({node_type for deps in file_deps.values() for pkg, node_type in deps.nodes if pkg == package})


def main(argv):
    if len(argv) < 3:
        print("usage: check_launch_files.py INSTALL_PREFIX LAUNCH_FILE...", file=sys.stderr)
        return 2
    prefix = os.path.realpath(argv[1])
    rospack = rospkg.RosPack()
    failed = 0
    for launch_file in argv[2:]:
        name = os.path.basename(launch_file)
        error = roslaunch.rlutil.check_roslaunch(launch_file)
        if error:
            print("FAILED: %s: %s" % (name, error.replace("\n", "; ")))
            failed += 1
            continue
        outside = []
        nodes = package_nodes(launch_file, "kiwi_controller")
        for node_type in nodes:
            paths = roslib.packages.find_node("kiwi_controller", node_type, rospack=rospack)
            if not paths or not os.path.realpath(paths[0]).startswith(prefix + os.sep):
                outside.append("%s at %s" % (node_type, paths[0] if paths else "nowhere"))
        if outside:
            print("FAILED: %s: not from %s: %s" % (name, prefix, ", ".join(outside)))
            failed += 1
        else:
            print("ok: %s: loads; its kiwi_controller nodes %s are installed" % (name, nodes or "(none)"))
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
