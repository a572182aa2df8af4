"""Runs one haptic session of the simulated rig, records it and writes its report.

    python -m hwall_py.session.run --session sessions/demo.yaml --report-dir build/demo \
        [--real-time-factor 1] [--map maps/....hwmap]

The session file is all it takes: its `scenario:` (relative to the session file) names the
simulated user's script, and the launch's nodes read it from there (any folder, any names).

It needs the ROS environment of the build (source build/devel/setup.bash; `make demo` does)
and sources nothing itself. What it does:
1. sets ROS_HOME and ROS_LOG_DIR inside the build tree when they are not set, so nothing is
   written to ~/.ros, and points ROS_MASTER_URI at a free local port, so the session never
   talks to (or clashes with) another master on this machine;
2. starts a master there (roscore), joins it with the recorder (rospy, in this process) and
   then starts `roslaunch hwall session.launch session:=... real_time_factor:=...`; the
   launch ends by itself when the session's scenario ends (its target source is required);
3. waits for the launch, at most duration * 3 + 60 s of wall time (duration: the launch's
   /hwall/session/end_s (or duration_s), stretched by 1 / real_time_factor below real time);
4. on every way out (end, failure, timeout, Ctrl-C, SIGTERM) stops the launch and the master
   (SIGINT, then SIGTERM, then SIGKILL to their process groups) and leaves nothing running;
   the children also get SIGINT should this process die without cleaning up (setpriv);
5. saves the recording (recording.npz), the launch's output (launch.log) and the report
   (summary.txt, summary.json, plots) in the report folder and prints its path;
6. with --record, the launch also records the session's topics to session.bag in the report
   folder (session.launch record:=true), and the session's meta data is appended to the bag,
   so that `hwall report --bag session.bag` gives this report again (docs/session_report.md).
Exit status: 0 done, 1 the launch failed or timed out (its log's tail is printed), 2 bad
arguments or environment.
"""
from __future__ import annotations

import argparse
import math
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
DEFAULT_LAUNCH = ("hwall", "session.launch")
DURATION_PARAM = "/hwall/session/duration_s"  # the scenario's length, sim time
END_PARAM = "/hwall/session/end_s"            # when the session ends (duration + a margin), if given
SCENARIO_PARAM = "/hwall/session/scenario_path"  # the scenario the target source resolved
TRACKING_PARAM = "/hwall/session/tracking"  # session.launch's tracking argument: camera or truth
THRESHOLD_PARAM_SUFFIX = "/contact_threshold_n"  # matched case-insensitively
MASTER_START_TIMEOUT_S = 30.0
PARAM_WAIT_TIMEOUT_S = 60.0   # wall time for the launch to load its parameters
WALL_TIMEOUT_FACTOR = 3.0
WALL_TIMEOUT_MARGIN_S = 60.0
FALLBACK_WALL_TIMEOUT_S = 900.0  # when the launch never says how long the session is
PROGRESS_PERIOD_S = 10.0
STOP_GRACE_S = (20.0, 5.0)    # after SIGINT, after SIGTERM; then SIGKILL
LOG_TAIL_LINES = 40


class SessionError(RuntimeError):
    """A failure to report as one clear line (and exit nonzero), not as a traceback."""

    def __init__(self, message: str, exit_code: int = 1):
        super().__init__(message)
        self.exit_code = exit_code


def check_session_file(path: Path) -> dict:
    """The session file as a mapping; SessionError(exit 2) naming the problem otherwise."""
    if not path.exists():
        sessions = sorted((REPO / "sessions").glob("*.yaml")) if (REPO / "sessions").is_dir() else []
        hint = ("; sessions here: " + ", ".join(str(p.relative_to(REPO)) for p in sessions)) if sessions else ""
        raise SessionError(f"session: no such file {path}{hint}", exit_code=2)
    if not path.is_file():
        raise SessionError(f"session: {path} is not a file (give a sessions/*.yaml file)", exit_code=2)
    import yaml

    try:
        content = yaml.safe_load(path.read_text())
    except yaml.YAMLError as error:
        raise SessionError(f"session: {path} is not valid YAML: {error}", exit_code=2) from error
    if not isinstance(content, dict):
        raise SessionError(f"session: {path} must hold a YAML mapping (name, actions, ...), "
                           f"not {type(content).__name__}", exit_code=2)
    scenario_path(path, content)
    return content


def scenario_path(session: Path, content: dict) -> Path:
    """The scenario the session names, resolved as the nodes' parser resolves it (relative to
    the session file); checked here so that a bad one fails before anything starts."""
    scenario = content.get("scenario")
    if not isinstance(scenario, str) or not scenario:
        raise SessionError(f"session: {session} has no 'scenario:' (the simulated user's script); add a line like "
                           f"'scenario: my_scenario.yaml', relative to the session file", exit_code=2)
    resolved = (session.parent / scenario) if not Path(scenario).is_absolute() else Path(scenario)
    if not resolved.is_file():
        raise SessionError(f"session: {session} names scenario '{scenario}', but {resolved} is not a file; give the "
                           f"scenario's path relative to the session file (or absolute)", exit_code=2)
    return resolved


def build_dir_of_devel_space() -> Path:
    """The build tree whose devel space provides the hwall messages (else REPO/build)."""
    from hwall_py.session.record import message_classes

    try:
        HapticStatus, _, _ = message_classes()
    except RuntimeError as error:
        raise SessionError(f"session: {error}", exit_code=2) from error
    for parent in Path(sys.modules[HapticStatus.__module__].__file__).resolve().parents:
        if parent.name == "devel":
            return parent.parent
    return REPO / "build"


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("localhost", 0))
        return s.getsockname()[1]


def prepare_environment() -> Path:
    """Sets the ROS variables this session's processes need; returns the build tree."""
    if shutil.which("roslaunch") is None or shutil.which("roscore") is None:
        raise SessionError("session: roslaunch/roscore not found on PATH; install the ROS packages (make setup)",
                           exit_code=2)
    build = build_dir_of_devel_space()
    import rospkg

    try:
        rospkg.RosPack().get_path("hwall")
    except rospkg.ResourceNotFound as error:
        raise SessionError("session: ROS does not know the package hwall (ROS_PACKAGE_PATH="
                           f"{os.environ.get('ROS_PACKAGE_PATH', '')!r}); run `source build/devel/setup.bash` "
                           "first", exit_code=2) from error
    os.environ.setdefault("ROS_HOME", str(build / "ros_home"))
    os.environ.setdefault("ROS_LOG_DIR", str(Path(os.environ["ROS_HOME"]) / "log"))
    Path(os.environ["ROS_LOG_DIR"]).mkdir(parents=True, exist_ok=True)
    if "ROS_HOSTNAME" not in os.environ and "ROS_IP" not in os.environ:
        os.environ["ROS_HOSTNAME"] = "localhost"  # the session is local; no name resolution
    os.environ["ROS_MASTER_URI"] = f"http://localhost:{free_port()}"
    return build


# Colours (ESC [ ... m) and terminal titles (ESC ] 2; ... BEL) that roslaunch prints.
_TERMINAL_ESCAPES = re.compile(r"\x1b\[[0-9;]*m|\x1b\]2;[^\x07]*\x07")


class Child:
    """A child process in its own process group, stopped group-wide."""

    def __init__(self, name: str, argv: list[str], log_path: Path):
        self.name = name
        self.log_path = log_path
        # setpriv: should this process die without cleaning up, the child gets SIGINT (its
        # graceful stop) instead of running on. Not preexec_fn: unsafe once rospy has threads.
        prefix = ["setpriv", "--pdeathsig", "INT"] if shutil.which("setpriv") else []
        self._log = open(log_path, "w")
        self.process = subprocess.Popen(prefix + argv, stdout=self._log, stderr=subprocess.STDOUT,
                                        stdin=subprocess.DEVNULL, start_new_session=True)
        self.pgid = self.process.pid

    def running(self) -> bool:
        return self.process.poll() is None

    def _group_alive(self) -> bool:
        try:
            os.killpg(self.pgid, 0)
            return True
        except (ProcessLookupError, PermissionError):
            return False

    def stop(self) -> None:
        """SIGINT, SIGTERM, SIGKILL to the whole group, each after a grace period."""
        for sig, grace_s in ((signal.SIGINT, STOP_GRACE_S[0]), (signal.SIGTERM, STOP_GRACE_S[1]), (signal.SIGKILL, 5.0)):
            if not self.running() and not self._group_alive():
                break
            try:
                os.killpg(self.pgid, sig)
            except ProcessLookupError:
                break
            deadline = time.monotonic() + grace_s
            while time.monotonic() < deadline and (self.running() or self._group_alive()):
                time.sleep(0.05)
        self.process.poll()
        self._log.close()

    def tail(self, lines: int = LOG_TAIL_LINES) -> str:
        """The last lines of the child's output, without roslaunch's terminal escapes."""
        if not self._log.closed:
            self._log.flush()
        text = _TERMINAL_ESCAPES.sub("", self.log_path.read_text(errors="replace")).splitlines()
        return "\n".join(text[-lines:])


def wait_for_master(master: Child, timeout_s: float) -> None:
    import rosgraph

    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if rosgraph.is_master_online():
            return
        if not master.running():
            raise SessionError(f"session: roscore exited with {master.process.returncode} before it was up:\n"
                               f"{master.tail()}")
        time.sleep(0.1)
    raise SessionError(f"session: the master at {os.environ['ROS_MASTER_URI']} did not come up in {timeout_s:g} s:\n"
                       f"{master.tail()}")


def find_contact_threshold(param_names: list[str], get_param) -> tuple[float | None, str]:
    """The controller's contact threshold from the parameter server: a parameter named
    */contact_threshold_N (any case), the controller's first when there are several."""
    names = [n for n in param_names if n.lower().endswith(THRESHOLD_PARAM_SUFFIX)]
    names.sort(key=lambda n: ("controller" not in n.lower(), n))
    for name in names:
        value = get_param(name)
        if isinstance(value, (int, float)) and math.isfinite(value) and value > 0:
            return float(value), f"parameter {name}"
    return None, "no */contact_threshold_N parameter"


# roslaunch's words for a node that ended: "[name] process has died [pid P, exit code C, ...",
# or for a required node "REQUIRED process [name] has died!" and the same on the next line.
# roslaunch itself exits 0 either way, so the exit codes come from its output.
_DIED = re.compile(r"(?:REQUIRED process \[(?P<required>[^\]]+)\] has died!\s*|\[(?P<name>[^\]]+)\] )"
                   r"process has died \[pid \d+, exit code (?P<code>-?\d+)")


def failed_processes(log_text: str) -> list[str]:
    """Nodes that roslaunch reports as died with a nonzero exit code."""
    return [f"{m['required'] or m['name']} (exit code {m['code']})" for m in _DIED.finditer(log_text)
            if int(m["code"]) != 0]


def wall_timeout_s(duration_s: float | None, real_time_factor: float) -> float:
    if duration_s is None or not duration_s > 0:
        return FALLBACK_WALL_TIMEOUT_S
    slowdown = 1.0 / real_time_factor if 0.0 < real_time_factor < 1.0 else 1.0
    return duration_s * slowdown * WALL_TIMEOUT_FACTOR + WALL_TIMEOUT_MARGIN_S


def _raise_on_sigterm(signum, frame):
    raise SystemExit(f"session: stopped by signal {signum}")


BAG_NAME = "session.bag"


def run_session(session: Path, report_dir: Path, real_time_factor: float = 1.0, map_path: Path | None = None,
                wall_timeout_override_s: float | None = None, launch_file: Path | None = None,
                record_bag: bool = False, launch_args: list[str] | None = None,
                view: bool = False, view_port: int = 8080) -> int:
    """Runs, records and reports one session; returns the exit status (see the module doc).
    launch_args: extra session.launch arguments (name:=value). view: the launch also starts the
    web viewer (session.launch view:=true) on view_port, whose URL is printed when it is up."""
    session = session.resolve()
    content = check_session_file(session)
    if launch_file is not None and not launch_file.is_file():
        raise SessionError(f"session: no launch file {launch_file}", exit_code=2)
    if map_path is not None and not map_path.is_file():
        raise SessionError(f"session: no map file {map_path}", exit_code=2)
    if not (real_time_factor >= 0.0 and math.isfinite(real_time_factor)):
        raise SessionError(f"session: --real-time-factor must be >= 0 (0: as fast as possible), "
                           f"not {real_time_factor}", exit_code=2)
    prepare_environment()
    report_dir = report_dir.resolve()
    report_dir.mkdir(parents=True, exist_ok=True)
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGTERM, _raise_on_sigterm)
        signal.signal(signal.SIGHUP, _raise_on_sigterm)

    from hwall_py.session.record import Recorder
    from hwall_py.session.report import write_report

    name = content.get("name", session.stem)
    print(f"session {name}: {session}, real time factor {real_time_factor:g}, "
          f"master {os.environ['ROS_MASTER_URI']}; launch output in {report_dir / 'launch.log'}", flush=True)
    master = launch = None
    recorder = Recorder()
    meta = {"session": str(session), "session_name": name, "scenario": str(scenario_path(session, content)),
            "real_time_factor": real_time_factor, "map": str(map_path) if map_path else None}
    failure = None
    wall_start = time.monotonic()
    try:
        master = Child("roscore", ["roscore", "-p", os.environ["ROS_MASTER_URI"].rsplit(":", 1)[1]],
                       report_dir / "roscore.log")
        wait_for_master(master, MASTER_START_TIMEOUT_S)
        import rospy

        # Joined before the launch sets /use_sim_time: the recorder keeps wall time and takes
        # every time from the messages' stamps.
        rospy.init_node("hwall_session_recorder", anonymous=True, disable_signals=True)
        recorder.start()
        where = [str(launch_file.resolve())] if launch_file is not None else list(DEFAULT_LAUNCH)
        argv = ["roslaunch", *where, f"session:={session}", f"real_time_factor:={real_time_factor:g}"]
        if map_path is not None:
            argv.append(f"map:={map_path.resolve()}")
        argv += list(launch_args or [])  # name:=value pairs of the launch's other arguments
        bag_path = report_dir / BAG_NAME
        if record_bag:
            for stale in (bag_path, bag_path.with_name(bag_path.name + ".active")):
                stale.unlink(missing_ok=True)  # a bag of an earlier run must not pass for this one's
            argv += ["record:=true", f"bag:={bag_path}"]
        if view:
            argv += ["view:=true", f"view_port:={view_port}"]
        launch = Child("roslaunch", argv, report_dir / "launch.log")
        if view:
            threading.Thread(target=_print_viewer_url, args=(launch,), daemon=True).start()
        failure = _wait_for_launch(launch, recorder, real_time_factor, meta, wall_timeout_override_s)
    finally:
        recorder.stop()
        if launch is not None:
            launch.stop()
        if "rospy" in sys.modules:  # while the master is up, so that rospy unregisters cleanly
            sys.modules["rospy"].signal_shutdown("session over")
        if master is not None:
            master.stop()
    meta["wall_time_s"] = time.monotonic() - wall_start
    meta["launch_exit_code"] = launch.process.returncode if launch else None
    recording = recorder.recording(meta)
    recording.save(report_dir / "recording.npz")
    if record_bag:
        failure = failure or _finish_bag(report_dir / BAG_NAME, meta)
    counts = recorder.counts()
    print(f"recorded {counts['status']} status, {counts['truth']} truth, {counts['target']} target messages "
          f"in {meta['wall_time_s']:.1f} s wall time", flush=True)
    if failure is None and counts["status"] == 0:
        failure = "no /hwall/status message arrived: is the controller running?"
    if counts["status"] > 0:
        write_report(recording, report_dir)
    if failure is not None:
        print(f"session failed: {failure}\n--- last lines of {launch.log_path if launch else 'launch.log'}:\n"
              f"{launch.tail() if launch else ''}", file=sys.stderr)
        return 1
    return 0


def _print_viewer_url(launch: Child, timeout_s: float = 120.0) -> None:
    """Prints the viewer's own line with its URL ("hwall view: open ...") from the launch's log
    when it appears, or why it did not."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline and launch.running():
        for line in launch.log_path.read_text(errors="replace").splitlines():
            if "hwall view: open" in line or line.startswith("hwall view:") or line.startswith("hwall_view:"):
                print(_TERMINAL_ESCAPES.sub("", line), flush=True)
                return
        time.sleep(0.5)
    if launch.running():
        print(f"session: the viewer printed no URL in {timeout_s:g} s; see {launch.log_path}", flush=True)


def _finish_bag(bag_path: Path, meta: dict) -> str | None:
    """Appends the meta to the closed bag; why the bag is unusable, or None."""
    from hwall_py.session.bag import append_meta

    if not bag_path.is_file():
        return (f"--record: the launch left no {bag_path}" +
                (" (only the unclosed .active file: rosbag record did not stop cleanly)"
                 if bag_path.with_name(bag_path.name + ".active").is_file() else ""))
    append_meta(bag_path, {k: v for k, v in meta.items() if k != "faults"})
    print(f"bag: {bag_path} (`hwall report --bag {bag_path}` reports it again)", flush=True)
    return None


def _wait_for_launch(launch: Child, recorder, real_time_factor: float, meta: dict,
                     wall_timeout_override_s: float | None) -> str | None:
    """Waits for the launch to end; returns why it failed, or None."""
    import rospy

    start = time.monotonic()
    duration_s = None
    while duration_s is None and launch.running() and time.monotonic() - start < PARAM_WAIT_TIMEOUT_S:
        try:
            if rospy.has_param(DURATION_PARAM):
                duration_s = float(rospy.get_param(DURATION_PARAM))
        except (OSError, ValueError, TypeError) as error:
            print(f"session: reading {DURATION_PARAM}: {error}", file=sys.stderr)
        if duration_s is None:
            time.sleep(0.2)
    end_s = None
    if launch.running():
        threshold, source = find_contact_threshold(rospy.get_param_names(), rospy.get_param)
        meta["contact_threshold_n"], meta["threshold_source"] = threshold, source
        end_s = rospy.get_param(END_PARAM, None)
        # The scenario the launch's target source resolved from the session file.
        meta["launch_scenario"] = rospy.get_param(SCENARIO_PARAM, None)
        meta["tracking"] = rospy.get_param(TRACKING_PARAM, None)
    meta["duration_s"] = duration_s
    session_s = float(end_s) if isinstance(end_s, (int, float)) else duration_s
    timeout_s = wall_timeout_override_s or wall_timeout_s(session_s, real_time_factor)
    if duration_s is None and launch.running():
        print(f"session: the launch set no {DURATION_PARAM}; waiting at most {timeout_s:g} s", flush=True)
    else:
        print(f"session: {_seconds(session_s)} s of sim time; wall timeout {timeout_s:.0f} s", flush=True)
    next_progress = time.monotonic() + PROGRESS_PERIOD_S
    while launch.running():
        if time.monotonic() - start > timeout_s:
            return f"timed out after {timeout_s:.0f} s of wall time (the session had not ended)"
        if time.monotonic() >= next_progress:
            print(f"session: {recorder.status_time_span_s():.1f} of {_seconds(session_s)} s sim time "
                  f"(statuses so far)", flush=True)
            next_progress += PROGRESS_PERIOD_S
        time.sleep(0.1)
    code = launch.process.returncode
    died = failed_processes(launch.log_path.read_text(errors="replace"))
    if code != 0:
        return f"roslaunch exited with {code}" + (f"; died: {', '.join(died)}" if died else "")
    if died:
        return "nodes died: " + ", ".join(died)
    return None


def _seconds(value: float | None) -> str:
    return "?" if value is None else f"{value:.1f}"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--session", type=Path, required=True, help="a sessions/*.yaml file")
    parser.add_argument("--report-dir", type=Path, required=True, help="where the report goes")
    parser.add_argument("--real-time-factor", type=float, default=1.0,
                        help="1 = real time (default), 0 = as fast as the machine allows")
    parser.add_argument("--map", type=Path, help="reachability map (default: the launch file's)")
    parser.add_argument("--wall-timeout-s", type=float, help="override duration * 3 + 60 s")
    parser.add_argument("--launch-file", type=Path,
                        help="another launch file with the same arguments (default: hwall session.launch)")
    parser.add_argument("--record", action="store_true",
                        help=f"also record the session's topics to REPORT_DIR/{BAG_NAME} (rosbag)")
    parser.add_argument("--view", action="store_true", help="also start the web viewer (docs/viewer.md)")
    parser.add_argument("--view-port", type=int, default=8080, help="--view: the viewer's port")
    args = parser.parse_args(argv)
    try:
        return run_session(args.session, args.report_dir, args.real_time_factor, args.map, args.wall_timeout_s,
                           args.launch_file, args.record, view=args.view, view_port=args.view_port)
    except SessionError as error:
        print(error, file=sys.stderr)
        return error.exit_code
    except KeyboardInterrupt:
        print("session: interrupted; every child process was stopped", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
