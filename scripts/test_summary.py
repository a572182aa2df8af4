"""Counts test cases in the JUnit XML files of a test run and prints one summary line.

Usage: test_summary.py RESULTS_DIR. rostest writes two files per launch: the launch-level
rostest-*.xml (one case per test node: "did the node produce results") and one file per
test node (rosunit-<node>.xml, its real cases). The per-node files are counted; a failed
launch-level case counts only when its node wrote no file (it crashed before reporting),
so that nothing is counted twice and nothing is lost.
"""
import sys
import xml.etree.ElementTree as ET
from pathlib import Path


def failure_lines(case: ET.Element, max_lines: int = 12) -> list[str]:
    """The failing case's name and the end of its message: CI logs show only the summary,
    so this is what tells which assertion failed."""
    problem = case.find("failure")
    if problem is None:
        problem = case.find("error")
    text = (problem.get("message") or "") + "\n" + (problem.text or "")
    lines = [line for line in text.strip().splitlines() if line.strip()]
    name = f"{case.get('classname', '')}.{case.get('name', '')}".lstrip(".")
    return [f"  FAILED {name}"] + [f"    {line}" for line in lines[-max_lines:]]


def count(path: Path) -> tuple[int, int, int]:
    passed = failed = skipped = 0
    for case in ET.parse(path).getroot().iter("testcase"):
        if case.find("failure") is not None or case.find("error") is not None:
            failed += 1
            print("\n".join(failure_lines(case)))
        elif case.find("skipped") is not None or case.get("status") in ("notrun", "disabled"):
            skipped += 1
        else:
            passed += 1
    return passed, failed, skipped


def crashed_test_nodes(launch_results: Path) -> list[str]:
    """Test nodes of a rostest launch that failed without writing rosunit-<name>.xml."""
    lost = []
    for case in ET.parse(launch_results).getroot().iter("testcase"):
        failed = case.find("failure") is not None or case.find("error") is not None
        name = case.get("name", "").removeprefix("test")
        if failed and not (launch_results.parent / f"rosunit-{name}.xml").exists():
            lost.append(name)
    return lost


def main() -> int:
    results = Path(sys.argv[1])
    totals = [0, 0, 0]
    for path in sorted(results.rglob("*.xml")):
        if path.name.startswith("rostest-"):
            lost = crashed_test_nodes(path)
            for name in lost:
                print(f"  {path.relative_to(results)}: test node {name} produced no results")
            totals[1] += len(lost)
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
