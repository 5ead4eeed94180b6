#!/usr/bin/env python3
"""Lists the skipped tests of a ctest JUnit report with their reasons, and fails when a test
that needs ../shared skipped although ../shared is present.

    report_skips.py JUNIT.xml [--shared-dir DIR]

A skip's reason is the line after gtest's "Skipped" marker in the test's output. A test
counts as needing the shared data when its reason says "real data not available" (the
VIKD_REQUIRE_SHARED macro of test/support/test_paths.h) or names the shared directory. Exit
status 1 when such a test skipped while DIR exists, else 0.
"""
import argparse
import os
import sys
import xml.etree.ElementTree as ET


def reason_of(output):
    lines = (output or "").splitlines()
    for i, line in enumerate(lines):
        if line.endswith(": Skipped") and i + 1 < len(lines):
            return lines[i + 1].strip()
    return "(no reason printed)"


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("junit")
    ap.add_argument("--shared-dir", default="")
    a = ap.parse_args()
    root = ET.parse(a.junit).getroot()
    cases = root.iter("testcase")
    skipped = [(c.get("name"), reason_of(c.findtext("system-out")))
               for c in cases if c.find("skipped") is not None]
    total = sum(1 for _ in root.iter("testcase"))
    print(f"tests: {total}, skipped: {len(skipped)}")
    for name, reason in skipped:
        print(f"  skipped {name}: {reason}")
    shared = os.path.realpath(a.shared_dir) if a.shared_dir else ""
    if shared and os.path.isdir(shared):
        needs = [n for n, r in skipped
                 if "real data not available" in r or a.shared_dir in r or shared in r]
        if needs:
            print(f"error: {len(needs)} test(s) needing {a.shared_dir} skipped although it is "
                  f"present: {', '.join(needs)}", file=sys.stderr)
            return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
