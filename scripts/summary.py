"""The end of a test run, from its reports: the N slowest pytest tests, then one line with the
counts of every suite, Rust's included:

    python3 scripts/summary.py [--slowest N] [--cargo CARGO_TEST.log] REPORT.xml ...

(scripts/test.sh and scripts/flake-hunt.sh call it). The last line reads
``total: P passed, F failed, S skipped``. Standard library only."""

from __future__ import annotations

import argparse
import os
import re
import xml.etree.ElementTree as ET


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--slowest", type=int, default=15)
    ap.add_argument("--cargo", help="cargo test's output (its 'test result:' lines)")
    ap.add_argument("reports", nargs="*")
    a = ap.parse_args()
    rows = []
    counts = {"passed": 0, "failed": 0, "skipped": 0}
    per_suite: dict[str, list[int]] = {}
    for path in a.reports:
        root = ET.parse(path).getroot()
        for suite in root.iter("testsuite"):
            name = suite.get("name", path)
            tally = per_suite.setdefault(name, [0, 0, 0])
            for case in suite.iter("testcase"):
                rows.append((float(case.get("time", 0.0)), name,
                             f"{case.get('classname', '')}::{case.get('name', '')}"))
                if case.find("failure") is not None or case.find("error") is not None:
                    kind = 1
                elif case.find("skipped") is not None:
                    kind = 2
                else:
                    kind = 0
                tally[kind] += 1
    if a.cargo and os.path.exists(a.cargo):
        tally = per_suite.setdefault("rust", [0, 0, 0])
        with open(a.cargo) as f:
            for line in f:
                if m := re.search(r"test result: \w+\. (\d+) passed; (\d+) failed; (\d+) ignored",
                                  line):
                    tally[0] += int(m[1])
                    tally[1] += int(m[2])
                    tally[2] += int(m[3])
    rows.sort(reverse=True)
    if rows and a.slowest:
        print(f"== the {min(a.slowest, len(rows))} slowest of {len(rows)} pytest tests")
        for t, suite, case in rows[:a.slowest]:
            print(f"{t:8.1f} s  {suite:8}  {case}")
        print()
    print("== tests per suite")
    for name, (p, f, s) in per_suite.items():
        print(f"{name:8} {p:5} passed {f:3} failed {s:3} skipped")
        counts["passed"] += p
        counts["failed"] += f
        counts["skipped"] += s
    print(f"total: {counts['passed']} passed, {counts['failed']} failed, "
          f"{counts['skipped']} skipped")


if __name__ == "__main__":
    main()
