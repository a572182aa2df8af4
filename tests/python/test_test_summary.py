"""scripts/test_summary.py counts each test case once: rostest's launch-level file counts
only when its test node crashed before writing its own results."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

SCRIPT = Path(__file__).resolve().parents[2] / "scripts" / "test_summary.py"


def write(path: Path, cases: str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(f'<?xml version="1.0"?><testsuite>{cases}</testsuite>')


def summarise(folder: Path) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(SCRIPT), str(folder)], capture_output=True, text=True)


def test_counts_passed_failed_skipped_once(tmp_path):
    write(tmp_path / "ctest.xml", '<testcase name="a"/><testcase name="b"><failure/></testcase>')
    write(tmp_path / "pytest.xml", '<testcase name="c"><skipped/></testcase><testcase name="d"/>')
    write(tmp_path / "rostest/hwall/rostest-x.xml", '<testcase name="testnode"/>')
    write(tmp_path / "rostest/hwall/rosunit-node.xml", '<testcase name="e"/><testcase name="f"/>')
    run = summarise(tmp_path)
    assert run.stdout.strip().splitlines()[-1] == "total: 4 passed, 1 failed, 1 skipped"
    assert run.returncode == 1


def test_crashed_rostest_node_counts_as_a_failure(tmp_path):
    write(tmp_path / "ctest.xml", '<testcase name="a"/>')
    write(tmp_path / "rostest/hwall/rostest-x.xml", '<testcase name="testnode"><failure/></testcase>')
    run = summarise(tmp_path)
    assert run.stdout.strip().splitlines()[-1] == "total: 1 passed, 1 failed, 0 skipped"
    assert "test node node produced no results" in run.stdout
    assert run.returncode == 1


def test_no_test_at_all_is_a_failure(tmp_path):
    write(tmp_path / "pytest.xml", "")
    run = summarise(tmp_path)
    assert run.stdout.strip().splitlines()[-1] == "total: 0 passed, 0 failed, 0 skipped"
    assert run.returncode == 1


def test_all_passed_exits_0(tmp_path):
    write(tmp_path / "ctest.xml", '<testcase name="a"/><testcase name="b" status="run"/>')
    assert summarise(tmp_path).returncode == 0


def test_failed_cases_are_named_with_their_message(tmp_path):
    write(tmp_path / "rostest/hwall/rosunit-node.xml",
          '<testcase classname="hwall.node" name="test_x"><failure message="x != y">Traceback\n'
          'AssertionError: 3 not less than 2 : A1 motor torque</failure></testcase>'
          '<testcase name="test_ok"/>')
    run = summarise(tmp_path)
    assert "FAILED hwall.node.test_x" in run.stdout
    assert "AssertionError: 3 not less than 2 : A1 motor torque" in run.stdout
    assert "test_ok" not in run.stdout
