"""bench/viewer_draw.py without a browser: its variants are checked before anything starts, and
the browser's CPU is split by Chromium process kind also when Chromium rewrote its command
line as one string (its process title)."""

from __future__ import annotations

import importlib.util
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def load_bench():
    sys.path.insert(0, str(ROOT / "bench"))
    spec = importlib.util.spec_from_file_location("bench_viewer_draw", ROOT / "bench" / "viewer_draw.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_an_unknown_variant_is_refused_naming_the_known_ones(capsys):
    bench = load_bench()
    with pytest.raises(SystemExit) as e:
        bench.main(["--variants", "current,no-such"])
    assert e.value.code == 2
    err = capsys.readouterr().err
    assert "no-such" in err and all(v in err for v in bench.VARIANTS)


def test_process_kind_reads_a_rewritten_command_line(tmp_path):
    bench = load_bench()
    # A child whose argv is one string with spaces, as Chromium's processes show in /proc.
    child = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(30)",
                              "/usr/lib/chromium/chromium --type=gpu-process --foo"])
    try:
        while not Path(f"/proc/{child.pid}/cmdline").read_bytes():  # Popen may return before the exec
            time.sleep(0.01)
        assert bench.process_kind(child.pid) == "gpu-process"
        assert bench.process_kind(os.getpid()) == "other"
    finally:
        child.kill()
        child.wait()
