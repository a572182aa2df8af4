"""The viewer's start with a session: session.launch's view:=true node, and scripts/hwall_view,
the #!/usr/bin/python3 node that runs `hwall view` in the venv's Python (websockets and yourdfpy live there)."""

from __future__ import annotations

import os
import subprocess
import xml.etree.ElementTree as ElementTree
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
SCRIPT = ROOT / "scripts" / "hwall_view"


def test_session_launch_starts_the_viewer_when_asked():
    launch = ElementTree.parse(ROOT / "launch_ros1" / "session.launch").getroot()
    args = {a.get("name"): a.get("default") for a in launch.iter("arg")}
    assert args.get("view") == "false", "view:=true is opt-in"
    assert args.get("view_port") == "8080"
    nodes = [n for n in launch.iter("node") if n.get("type") == "hwall_view"]
    assert len(nodes) == 1 and nodes[0].get("if") == "$(arg view)"
    assert "--port $(arg view_port)" in nodes[0].get("args")
    assert nodes[0].get("required") in (None, "false"), "a viewer that fails must not end the session"


def test_the_node_script_runs_hwall_view_in_the_venv():
    assert os.access(SCRIPT, os.X_OK), f"{SCRIPT} must be executable (roslaunch runs it)"
    assert SCRIPT.read_text().startswith("#!/usr/bin/python3\n")
    if not (ROOT / ".venv" / "bin" / "python").exists():
        pytest.skip("no .venv (make setup)")
    # Debian's Python has no websockets >= 13 nor yourdfpy: the script runs itself again in the venv; roslaunch's
    # remappings are dropped.
    done = subprocess.run(["/usr/bin/python3", str(SCRIPT), "--help", "__name:=view", "__log:=/tmp/x.log"],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert "usage: hwall view" in done.stdout and "--bag" in done.stdout
