"""Counts test cases in the JUnit XML files of a test run and prints one summary line.

Usage: test_summary.py RESULTS_DIR. rostest writes two files per launch (the launch-level
rostest-*.xml and one per test node); only the per-node files are counted, so that no test
case is counted twice.
"""
import sys
import xml.etree.ElementTree as ET
from pathlib import Path


def count(path: Path) -> tuple[int, int, int]:
    passed = failed = skipped = 0
    for case in ET.parse(path).getroot().iter("testcase"):
        if case.find("failure") is not None or case.find("error") is not None:
            failed += 1
        elif case.find("skipped") is not None or case.get("status") in ("notrun", "disabled"):
            skipped += 1
        else:
            passed += 1
    return passed, failed, skipped


def main() -> int:
    results = Path(sys.argv[1])
    totals = [0, 0, 0]
    for path in sorted(results.rglob("*.xml")):
        if path.name.startswith("rostest-"):
            continue
        try:
            numbers = count(path)
        except ET.ParseError as error:
            print(f"{path}: unreadable test results ({error})")
            totals[1] += 1
            continue
        print(f"  {path.relative_to(results)}: {numbers[0]} passed, {numbers[1]} failed, {numbers[2]} skipped")
        totals = [a + b for a, b in zip(totals, numbers)]
    print(f"total: {totals[0]} passed, {totals[1]} failed, {totals[2]} skipped")
    return 1 if totals[1] or totals[0] == 0 else 0


if __name__ == "__main__":
    sys.exit(main())
