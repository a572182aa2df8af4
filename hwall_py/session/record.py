"""A session's recording: the controller's status, the simulator's truth and the targets.

Recording holds three streams of numpy columns (one row per message, times in seconds of
the messages' header stamps, i.e. sim time) and a JSON-able meta dict:
- status (hwall/HapticStatus, ~100 Hz): mode, target, estimated normal forces, contact flags,
  measured and reference panel position and normal (base frame), speed, door state;
- truth (hwall/SimTruth, ~1 kHz): the palm's true force on the board (panel frame), the
  true palm position (base frame), the true contact flag;
- target (hwall/HapticTarget, ~100 Hz): kind, id, contact point, door parameters;
- user (hwall/UserState, 30 Hz; optional: recordings from before it, or without a user, have
  none): the tracked palm the controller and the target source were given, and its confidence
  (with tracking:=camera the tracker's, beside the truth's palm in `truth`).
It is saved as one .npz file (keys "<stream>.<column>" plus "meta", a JSON string) so that
the report can be re-run on it without ROS (`python -m hwall_py.session.report`).

Recorder subscribes the three topics with rospy and appends each message's values as one
tuple (list.append is atomic, so the subscriber threads need no lock); recording() turns
what has arrived into a Recording. The message classes come from the catkin devel space
(source build/devel/setup.bash), imported only when a Recorder starts.
"""
from __future__ import annotations

import json
import math
import sys
from functools import partial
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

STATUS_TOPIC = "/hwall/status"
TRUTH_TOPIC = "/hwall/sim/truth"
TARGET_TOPIC = "/hwall/target"
USER_TOPIC = "/hwall/user"

# Column name -> number of values per row (1: a plain column, 3: an (N, 3) array).
STATUS_COLUMNS: dict[str, int] = {
    "t_s": 1, "seq": 1, "mode": 1, "target_id": 1, "reachable": 1, "sample_index": 1,
    "normal_force_n": 1, "normal_force_static_n": 1, "in_contact": 1, "board_arrived": 1,
    "p_panel_m": 3, "n_panel": 3, "p_ref_m": 3, "n_ref": 3,
    "panel_speed_mps": 1, "door_angle_rad": 1, "door_displacement_m": 1, "contact_time_s": 1,
}
TRUTH_COLUMNS: dict[str, int] = {"t_s": 1, "seq": 1, "f_panel_n": 3, "p_palm_m": 3, "in_contact": 1}
TARGET_COLUMNS: dict[str, int] = {
    "t_s": 1, "seq": 1, "kind": 1, "target_id": 1, "wall_yaw_rad": 1, "sample_index": 1,
    "p_contact_m": 3, "p_hinge_m": 3, "door_width_m": 1, "door_k_n_per_m": 1, "door_b_n_s_per_m": 1,
}
STREAMS: dict[str, dict[str, int]] = {"status": STATUS_COLUMNS, "truth": TRUTH_COLUMNS, "target": TARGET_COLUMNS}
# The optional stream (not in STREAMS: the report's required three, which the benchmark's
# LoopRecording writes too): empty when absent.
USER_COLUMNS: dict[str, int] = {"t_s": 1, "seq": 1, "p_palm_m": 3, "confidence": 1}
# Columns stored as integers or booleans (the rest are float64).
_INT_COLUMNS = {"seq", "mode", "target_id", "sample_index", "kind"}
_BOOL_COLUMNS = {"reachable", "in_contact", "board_arrived"}


def _column_dtype(name: str):
    if name in _BOOL_COLUMNS:
        return np.bool_
    if name in _INT_COLUMNS:
        return np.int64
    return np.float64


@dataclass
class Recording:
    """Three streams of columns (and the optional user stream), each sorted by t_s, and the
    session's meta data."""

    status: dict[str, np.ndarray]
    truth: dict[str, np.ndarray]
    target: dict[str, np.ndarray]
    meta: dict[str, Any] = field(default_factory=dict)
    user: dict[str, np.ndarray] | None = None

    def __post_init__(self) -> None:
        if not self.user:
            self.user = {name: np.zeros((0,) if w == 1 else (0, w)) for name, w in USER_COLUMNS.items()}
        for stream, columns in [*STREAMS.items(), ("user", USER_COLUMNS)]:
            data = getattr(self, stream)
            missing = [name for name in columns if name not in data]
            if missing:
                raise ValueError(f"recording: stream {stream!r} lacks the columns {missing}; "
                                 f"a {stream} stream needs {list(columns)}")
            rows = len(data["t_s"])
            for name, width in columns.items():
                value = np.asarray(data[name], dtype=_column_dtype(name))
                expected = (rows,) if width == 1 else (rows, width)
                if value.shape != expected:
                    raise ValueError(f"recording: {stream}.{name} has shape {value.shape}, expected {expected} "
                                     f"(one row per message, {rows} messages)")
                data[name] = value
            order = np.argsort(data["t_s"], kind="stable")
            if np.any(order != np.arange(rows)):
                for name in columns:
                    data[name] = data[name][order]

    def rows(self, stream: str) -> int:
        return len(getattr(self, stream)["t_s"])

    def time_span_s(self) -> tuple[float, float]:
        """First and last message time over all streams (0, 0 when empty)."""
        times = [getattr(self, s)["t_s"] for s in STREAMS if self.rows(s)]
        if not times:
            return 0.0, 0.0
        return float(min(t[0] for t in times)), float(max(t[-1] for t in times))

    def dropped(self, stream: str) -> int | None:
        """Messages missing from the stream by the gaps in its header sequence numbers (roscpp
        and rospy number each topic's messages); None when they are not numbered."""
        seq = getattr(self, stream)["seq"]
        if len(seq) < 2 or not np.all(np.diff(seq) > 0):
            return None
        return int(np.sum(np.diff(seq) - 1))

    def longest_gap_s(self, stream: str) -> float:
        """The longest time between two consecutive messages (0 with fewer than two)."""
        t = getattr(self, stream)["t_s"]
        return float(np.max(np.diff(t))) if len(t) > 1 else 0.0

    def save(self, path: Path) -> None:
        arrays = {f"{stream}.{name}": getattr(self, stream)[name] for stream in STREAMS for name in STREAMS[stream]}
        arrays.update({f"user.{name}": self.user[name] for name in USER_COLUMNS})
        arrays["meta"] = np.array(json.dumps(self.meta))
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        with open(path, "wb") as f:  # a file object: savez would otherwise append ".npz"
            np.savez_compressed(f, **arrays)

    @classmethod
    def load(cls, path: Path) -> "Recording":
        path = Path(path)
        if not path.is_file():
            raise FileNotFoundError(f"recording: no such file {path}; `python -m hwall_py.session.run` writes "
                                    f"recording.npz into its report folder")
        with np.load(path, allow_pickle=False) as data:
            streams = {s: {} for s in [*STREAMS, "user"]}
            for key in data.files:
                if key == "meta":
                    continue
                stream, _, name = key.partition(".")
                if stream in streams:
                    streams[stream][name] = data[key]
            meta = json.loads(str(data["meta"])) if "meta" in data.files else {}
        return cls(meta=meta, **streams)

    @classmethod
    def from_rows(cls, rows: dict[str, list[tuple]], meta: dict[str, Any]) -> "Recording":
        """From one flat tuple per message per stream, values in STREAMS' (and USER_COLUMNS')
        column order."""
        streams = {}
        for stream, columns in [*STREAMS.items(), ("user", USER_COLUMNS)]:
            width = sum(columns.values())
            table = np.array(rows.get(stream, []), dtype=np.float64).reshape(-1, width)
            data, col = {}, 0
            for name, w in columns.items():
                block = table[:, col:col + w]
                data[name] = block[:, 0].copy() if w == 1 else block.copy()
                col += w
            streams[stream] = data
        return cls(meta=meta, **streams)


def message_module():
    """The generated hwall.msg module (its constants: HapticStatus.HOLD, HapticTarget.DOOR...).
    From the ROS environment when sourced (build/devel/setup.bash); otherwise from the build
    tree beside this package (build/devel, what `make build` makes), so that the report runs
    on a saved recording without ROS set up. RuntimeError saying what to do if neither has it."""
    try:
        import hwall.msg as msg
        return msg
    except ImportError:
        pass
    root = Path(__file__).resolve().parents[2]
    for devel in (root / "build" / "devel" / "lib").glob("python3*/dist-packages"):
        if (devel / "hwall" / "msg").is_dir():
            sys.path.append(str(devel))
            sys.modules.pop("hwall", None)
            try:
                import hwall.msg as msg
                return msg
            except ImportError:
                sys.path.remove(str(devel))
    raise RuntimeError("the generated hwall messages (hwall.msg) are not importable: run `make build`, or "
                       "`source build/devel/setup.bash` for another build tree")


def message_classes():
    """HapticStatus, HapticTarget, SimTruth from the devel space; RuntimeError saying what to
    do when they are missing or older than msg/*.msg (the fields the recorder reads)."""
    try:
        from hwall.msg import HapticStatus, HapticTarget, SimTruth
    except ImportError as error:
        raise RuntimeError(f"the hwall messages are not importable ({error}); run `source "
                           f"build/devel/setup.bash` first (make demo does; `make build` makes them)") from error
    needed = {HapticStatus: ("normal_force_static_n", "in_contact", "board_arrived", "panel_pose", "panel_reference",
                             "panel_speed_mps", "door_displacement_m", "contact_time"),
              SimTruth: ("contact_wrench_panel", "palm", "in_contact"),
              HapticTarget: ("contact_point_m", "door_stiffness_n_per_m")}
    for cls, fields in needed.items():
        missing = [name for name in fields if name not in cls.__slots__]
        if missing:
            raise RuntimeError(f"{cls._type} in the devel space ({sys.modules[cls.__module__].__file__}) lacks "
                               f"{', '.join(missing)}: it is older than msg/; rebuild (make build)")
    return HapticStatus, HapticTarget, SimTruth


def _stamp_s(header) -> float:
    return header.stamp.secs + 1e-9 * header.stamp.nsecs


def _normal(q) -> tuple[float, float, float]:
    """The z axis (the board normal, for a panel pose) of a unit quaternion."""
    x, y, z, w = q.x, q.y, q.z, q.w
    norm_sq = x * x + y * y + z * z + w * w
    if not norm_sq > 0.0:
        return (math.nan, math.nan, math.nan)
    s = 2.0 / norm_sq
    return (s * (x * z + w * y), s * (y * z - w * x), 1.0 - s * (x * x + y * y))


def _xyz(p) -> tuple[float, float, float]:
    return (p.x, p.y, p.z)


class MessageRows:
    """One tuple per message of each stream (values in STREAMS' column order) and the
    controller's fault texts as they change: what the live Recorder and a bag's reader both
    turn messages into, so that a recording from a bag equals the live one message for
    message. Appending is atomic (list.append), so subscriber threads need no lock."""

    def __init__(self) -> None:
        self.rows: dict[str, list[tuple]] = {s: [] for s in [*STREAMS, "user"]}
        self.faults: list[tuple[float, str]] = []  # (time, text) whenever status.fault changes
        self._last_fault = ""

    def add(self, stream: str, m) -> None:
        """Appends one message of the named stream ("status", "truth", "target" or "user")."""
        getattr(self, f"_add_{stream}")(m)

    def counts(self) -> dict[str, int]:
        return {s: len(rows) for s, rows in self.rows.items()}

    def recording(self, meta: dict[str, Any] | None = None) -> Recording:
        meta = dict(meta or {})
        meta["faults"] = [[t, text] for t, text in self.faults]
        return Recording.from_rows({s: list(rows) for s, rows in self.rows.items()}, meta)

    def _add_status(self, m) -> None:
        t = _stamp_s(m.header)
        if m.fault != self._last_fault:
            self._last_fault = m.fault
            self.faults.append((t, m.fault))
        self.rows["status"].append((
            t, m.header.seq, m.mode, m.target_id, m.reachable, m.sample_index,
            m.normal_force_n, m.normal_force_static_n, m.in_contact, m.board_arrived,
            *_xyz(m.panel_pose.position), *_normal(m.panel_pose.orientation),
            *_xyz(m.panel_reference.position), *_normal(m.panel_reference.orientation),
            m.panel_speed_mps, m.door_angle_rad, m.door_displacement_m, m.contact_time))

    def _add_truth(self, m) -> None:
        f = m.contact_wrench_panel.force
        self.rows["truth"].append((_stamp_s(m.header), m.header.seq, f.x, f.y, f.z,
                                   *_xyz(m.palm.position), m.in_contact))

    def _add_user(self, m) -> None:
        self.rows["user"].append((_stamp_s(m.header), m.header.seq, *_xyz(m.palm_m), m.confidence))

    def _add_target(self, m) -> None:
        self.rows["target"].append((
            _stamp_s(m.header), m.header.seq, m.kind, m.target_id, m.wall_yaw_rad, m.sample_index,
            *_xyz(m.contact_point_m), *_xyz(m.hinge_point_m), m.door_width_m,
            m.door_stiffness_n_per_m, m.door_damping_n_s_per_m))


class Recorder:
    """Subscribes status, truth, target and user (rospy.init_node must have been called)."""

    def __init__(self, queue_size: int = 100_000):
        self._queue_size = queue_size
        self._rows = MessageRows()
        self._subscribers = []

    def start(self) -> None:
        import rospy

        HapticStatus, HapticTarget, SimTruth = message_classes()
        from hwall.msg import UserState
        # A large receive buffer and queue: the 1 kHz truth must not be dropped while Python
        # is busy; tcp_nodelay keeps the small messages from being batched late.
        options = dict(queue_size=self._queue_size, buff_size=1 << 24, tcp_nodelay=True)
        self._subscribers = [
            rospy.Subscriber(STATUS_TOPIC, HapticStatus, partial(self._rows.add, "status"), **options),
            rospy.Subscriber(TRUTH_TOPIC, SimTruth, partial(self._rows.add, "truth"), **options),
            rospy.Subscriber(TARGET_TOPIC, HapticTarget, partial(self._rows.add, "target"), **options),
            rospy.Subscriber(USER_TOPIC, UserState, partial(self._rows.add, "user"), **options),
        ]

    def stop(self) -> None:
        for subscriber in self._subscribers:
            subscriber.unregister()
        self._subscribers = []

    def counts(self) -> dict[str, int]:
        return self._rows.counts()

    def status_time_span_s(self) -> float:
        """Sim time from the first status to the latest (0 before two have arrived)."""
        rows = self._rows.rows["status"]
        return rows[-1][0] - rows[0][0] if len(rows) > 1 else 0.0

    def recording(self, meta: dict[str, Any] | None = None) -> Recording:
        return self._rows.recording(meta)
