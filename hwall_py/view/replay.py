"""`hwall view --bag FILE`: a recorded session (the demo's session.bag, `record:=true`) replayed
in the viewer, with play/pause and a time slider.

The bag is read with the session's own reader (hwall_py.session.bag: open_bag's checks, and
read_bag's Recording for the status and target streams the report uses); what the report does
not need (the joint states, the tracked user, the truth's head, the vr_world -> world tf and the
scene's doors) is read here from the same bag. Every stream is kept as arrays sorted by the
messages' header stamps (sim time); Tape.show(scene, t) draws, stream by stream, the last
message at or before t, as the live feed would have drawn it.
"""

from __future__ import annotations

import dataclasses
import math
import threading
from pathlib import Path

import numpy as np

from hwall_py.view.ros_source import yaw_of_quaternion

JOINTS_TOPIC = "/iiwa/joint_states"
USER_TOPIC = "/hwall/user"
TRUTH_TOPIC = "/hwall/sim/truth"
USER_TRUTH_TOPIC = "/hwall/sim/user_truth"
DOORS_TOPIC = "/hwall/vr/doors"
REPLAY_RATE_HZ = 30.0


def _stamp(message, bag_time) -> float:
    stamp = message.header.stamp.to_sec() if hasattr(message, "header") else 0.0
    return stamp if stamp > 0 else bag_time.to_sec()


@dataclasses.dataclass
class Stream:
    t_s: np.ndarray
    values: list

    def at(self, t_s: float):
        """The last value at or before t_s (None before the first)."""
        i = int(np.searchsorted(self.t_s, t_s, side="right")) - 1
        return self.values[i] if i >= 0 else None

    @staticmethod
    def of(rows: list[tuple[float, object]]) -> "Stream":
        rows.sort(key=lambda r: r[0])
        return Stream(np.array([r[0] for r in rows], dtype=float), [r[1] for r in rows])


@dataclasses.dataclass
class Tape:
    """A session's streams, each a Stream of what the scene's setters take."""

    path: Path
    joints: Stream
    status: Stream
    target: Stream
    user: Stream
    truth: Stream
    placement: Stream
    doors: Stream
    meta: dict

    @property
    def span_s(self) -> tuple[float, float]:
        starts = [s.t_s[0] for s in self._streams() if len(s.t_s)]
        ends = [s.t_s[-1] for s in self._streams() if len(s.t_s)]
        return (min(starts), max(ends)) if starts else (0.0, 0.0)

    def _streams(self):
        return (self.joints, self.status, self.target, self.user, self.truth, self.placement, self.doors)

    def counts(self) -> dict[str, int]:
        names = ("joints", "status", "target", "user", "truth", "placement", "doors")
        return {name: len(s.t_s) for name, s in zip(names, self._streams())}

    def show(self, scene, t_s: float, slicer=None) -> None:
        """Draws the session at sim time t_s."""
        q = self.joints.at(t_s)
        if q is not None:
            scene.set_joints(q)
        status = self.status.at(t_s)
        if status is not None:
            scene.set_status(*status)
        target = self.target.at(t_s)
        if target is not None:
            kind, target_id, yaw, p_contact, p_hinge = target
            scene.set_target(kind, yaw, p_contact, bool(status[2]) if status is not None else False, p_hinge)
            if slicer is not None:
                before = slicer.key
                points = slicer.points_for(kind, target_id, yaw, p_contact)
                if slicer.key != before:
                    scene.set_slice(points)
        user = self.user.at(t_s)
        if user is not None:
            scene.set_user(*user)
        truth = self.truth.at(t_s)
        if truth is not None:
            scene.set_truth(*truth)
        placement = self.placement.at(t_s)
        if placement is not None:
            scene.place_building(*placement)
        doors = self.doors.at(t_s)
        if doors is not None:
            scene.set_door_angles(doors)


def read_tape(path: Path, joint_names: list[str]) -> Tape:
    """The Tape of a session's bag; hwall_py.session.bag.BagError when it is not one (no file,
    not a bag, no status stream, a topic of the wrong type) or has no joint states."""
    from hwall_py.session.bag import BagError, open_bag, read_bag

    path = Path(path)
    recording = read_bag(path)
    s = recording.status
    yaw_ref = np.arctan2(s["n_ref"][:, 1], s["n_ref"][:, 0])
    status = Stream(s["t_s"], [(int(s["mode"][i]), int(s["target_id"][i]), bool(s["reachable"][i]),
                                float(s["normal_force_n"][i]), float(s["door_angle_rad"][i]),
                                tuple(s["p_ref_m"][i]), float(yaw_ref[i])) for i in range(len(s["t_s"]))])
    g = recording.target
    target = Stream(g["t_s"], [(int(g["kind"][i]), int(g["target_id"][i]), float(g["wall_yaw_rad"][i]),
                                tuple(g["p_contact_m"][i]), tuple(g["p_hinge_m"][i])) for i in range(len(g["t_s"]))])
    index = {name: i for i, name in enumerate(joint_names)}
    rows: dict[str, list] = {k: [] for k in ("joints", "user", "truth", "user_truth", "placement", "doors")}
    with open_bag(path) as bag:
        for topic, m, bag_time in bag.read_messages(topics=[JOINTS_TOPIC, USER_TOPIC, TRUTH_TOPIC, USER_TRUTH_TOPIC,
                                                            "/tf", DOORS_TOPIC]):
            if topic == JOINTS_TOPIC:
                if len(m.name) != len(m.position):
                    continue
                q = [0.0] * len(index)
                for name, value in zip(m.name, m.position):
                    if name in index:
                        q[index[name]] = value
                if all(math.isfinite(v) for v in q):
                    rows["joints"].append((_stamp(m, bag_time), q))
            elif topic == USER_TOPIC:
                rows["user"].append((_stamp(m, bag_time), ((m.head_m.x, m.head_m.y, m.head_m.z),
                                                           (m.palm_m.x, m.palm_m.y, m.palm_m.z), m.confidence > 0)))
            elif topic == TRUTH_TOPIC:
                h, p = m.head.position, m.palm.position
                rows["truth"].append((_stamp(m, bag_time), ((h.x, h.y, h.z), (p.x, p.y, p.z))))
            elif topic == USER_TRUTH_TOPIC:
                rows["user_truth"].append((_stamp(m, bag_time), ((m.head_m.x, m.head_m.y, m.head_m.z),
                                                                 (m.palm_m.x, m.palm_m.y, m.palm_m.z))))
            elif topic == "/tf":
                for tf in m.transforms:
                    if tf.header.frame_id.lstrip("/") == "vr_world" and tf.child_frame_id.lstrip("/") == "world":
                        t = tf.transform.translation
                        rows["placement"].append((_stamp(tf, bag_time),
                                                  (t.x, t.y, yaw_of_quaternion(tf.transform.rotation))))
            elif topic == DOORS_TOPIC and len(m.name) == len(m.position):
                rows["doors"].append((_stamp(m, bag_time), dict(zip(m.name, m.position))))
    if not rows["joints"]:
        raise BagError(f"bag: {path} has no {JOINTS_TOPIC} to show the rig; record it too "
                       f"(session.launch's record_topics holds it)")
    return Tape(path, Stream.of(rows["joints"]), status, target, Stream.of(rows["user"]),
                Stream.of(rows["truth"] or rows["user_truth"]), Stream.of(rows["placement"]),
                Stream.of(rows["doors"]), dict(recording.meta))


class Player:
    """The replay's controls in the viewer's panel: Play/Pause, the time slider (s from the
    session's first message) and the speed; a thread draws the tape REPLAY_RATE_HZ times a
    second of wall time while playing."""

    def __init__(self, scene, tape: Tape, slicer=None, speed: float = 1.0):
        self.scene, self.tape, self.slicer = scene, tape, slicer
        self.t0_s, self.t1_s = tape.span_s
        self.t_s = self.t0_s
        self.playing = False
        self._stop = threading.Event()
        self._lock = threading.Lock()
        gui = scene.server.gui
        folder = gui.add_folder("Replay")
        with folder:
            self.button = gui.add_button("Play")
            self.slider = gui.add_slider("Time (s)", min=0.0, max=max(0.01, round(self.t1_s - self.t0_s, 2)),
                                         step=0.01, initial_value=0.0)
            self.speed = gui.add_dropdown("Speed", options=("0.25", "0.5", "1", "2", "4"),
                                          initial_value=f"{speed:g}" if f"{speed:g}" in ("0.25", "0.5", "1", "2", "4")
                                          else "1")
            self.file_text = gui.add_text("Bag", initial_value=tape.path.name, disabled=True)
        self.button.on_click(lambda _: self.toggle())
        self.slider.on_update(self._on_slider)
        self.seek(self.t0_s)
        self._thread = threading.Thread(target=self._run, daemon=True, name="hwall-view-replay")
        self._thread.start()

    def toggle(self) -> None:
        with self._lock:
            if not self.playing and self.t_s >= self.t1_s:
                self.t_s = self.t0_s  # played to the end: Play starts again
            self.playing = not self.playing
            self.button.label = "Pause" if self.playing else "Play"

    def _on_slider(self, event) -> None:
        if event.client is None:
            return  # our own update of the slider while playing
        self.seek(self.t0_s + float(self.slider.value))

    def seek(self, t_s: float) -> None:
        with self._lock:
            self.t_s = min(max(float(t_s), self.t0_s), self.t1_s)
            self.tape.show(self.scene, self.t_s, self.slicer)

    def _run(self) -> None:
        period_s = 1.0 / REPLAY_RATE_HZ
        while not self._stop.wait(period_s):
            with self._lock:
                if not self.playing:
                    continue
                self.t_s = min(self.t_s + period_s * float(self.speed.value), self.t1_s)
                self.tape.show(self.scene, self.t_s, self.slicer)
                self.slider.value = round(self.t_s - self.t0_s, 2)
                if self.t_s >= self.t1_s:
                    self.playing = False
                    self.button.label = "Play"

    def close(self) -> None:
        self._stop.set()
        self._thread.join()


__all__ = ["Player", "Stream", "Tape", "read_tape"]
