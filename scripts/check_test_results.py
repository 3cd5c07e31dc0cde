#!/usr/bin/python3
"""Fail when a rostest ran no test case: rostest reports such a run as SUCCESS (e.g. when the
test node was killed because another node took its name), so catkin_test_results cannot see it.

Usage: check_test_results.py <test_results_dir>. Every rosunit-*.xml must hold at least one
<testcase>; each directory needs as many rosunit-*.xml as rostest-*.xml.
"""
import pathlib
import sys
import xml.etree.ElementTree as ET


def main(root: str) -> int:
    bad = []
    base = pathlib.Path(root)
    for suite_dir in sorted({p.parent for p in base.rglob("rostest-*.xml")}):
        # catkin names each rostest's summary rostest-<file>.xml; its client writes rosunit-<test-name>.xml
        rostests = len(list(suite_dir.glob("rostest-*.xml")))
        clients = len(list(suite_dir.glob("rosunit-*.xml")))
        if clients < rostests:
            bad.append(f"{suite_dir}: {rostests} rostest suites but only {clients} client results "
                       "(a test node never reported)")
    for unit in sorted(base.rglob("rosunit-*.xml")):
        try:
            cases = ET.parse(unit).getroot().iter("testcase")
            count = sum(1 for _ in cases)
        except ET.ParseError:
            count = 0
        if count == 0:
            bad.append(f"{unit}: ran 0 test cases")
    for line in bad:
        print(f"[check_test_results] {line}")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1] if len(sys.argv) > 1 else "build/test_results"))
