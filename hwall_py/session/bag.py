"""A session's rosbag: what `record:=true` records, and a Recording read back from it.

The report (hwall_py.session.report) works on a Recording. A live session builds one from
the messages the recorder receives; a bag recorded on the real robot or in simulation
(`roslaunch hwall session.launch record:=true`, or `python -m hwall_py.session.run --record`;
the launch file's `record_topics` lists what is recorded, REPORT_TOPICS among them)
is turned into the same Recording by the same code (record.MessageRows), message for
message, so that `hwall report --bag FILE` gives the report the live session gave.

What a bag does not hold (the session's name, the controller's contact threshold: they are
parameters, not messages) the session runner appends after the session as one JSON string on
META_TOPIC. A bag without it (e.g. recorded on the real robot with plain roslaunch) is
reported with the threshold given on the command line, or the report's default, and says so.
"""
from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from hwall_py.session.record import STATUS_TOPIC, STREAMS, TARGET_TOPIC, TRUTH_TOPIC, USER_TOPIC, MessageRows, Recording

META_TOPIC = "/hwall/session/meta"
# The report's streams by topic, with the message type each must have.
REPORT_TOPICS = {STATUS_TOPIC: ("status", "hwall/HapticStatus"),
                 TRUTH_TOPIC: ("truth", "hwall/SimTruth"),
                 TARGET_TOPIC: ("target", "hwall/HapticTarget"),
                 USER_TOPIC: ("user", "hwall/UserState")}
class BagError(ValueError):
    """A bag that cannot be reported, with what to do."""


def open_bag(path: Path):
    """A session's bag opened for reading (rosbag.Bag); BagError when there is no such file (an
    unclosed .active one is named, with its repair) or it is not a readable rosbag."""
    import rosbag

    path = Path(path)
    if not path.is_file():
        active = path.with_name(path.name + ".active")
        hint = (f"; {active} exists: the recording was not closed (rosbag record was killed); "
                f"`rosbag reindex {active}` repairs it") if active.is_file() else ""
        raise BagError(f"bag: no such file {path}{hint}")
    try:
        return rosbag.Bag(str(path))
    except (rosbag.ROSBagException, OSError) as error:
        raise BagError(f"bag: {path} is not a readable rosbag ({error}); `rosbag check {path}` says more") from error


def read_bag(path: Path, contact_threshold_n: float | None = None) -> Recording:
    """The Recording of a session's bag. BagError when the file is not a bag, lacks the
    status stream, or holds a report topic with another message type."""
    path = Path(path)
    with open_bag(path) as bag:
        info = bag.get_type_and_topic_info().topics
        for topic, (stream, datatype) in REPORT_TOPICS.items():
            if topic in info and info[topic].msg_type != datatype:
                raise BagError(f"bag: {path}: {topic} holds {info[topic].msg_type}, the report needs {datatype}")
        if STATUS_TOPIC not in info:
            raise BagError(f"bag: {path} has no {STATUS_TOPIC} (topics: {', '.join(sorted(info)) or 'none'}); "
                           f"record it with `roslaunch hwall session.launch record:=true` or "
                           f"`rosbag record {' '.join(REPORT_TOPICS)}`")
        rows = MessageRows()
        meta: dict[str, Any] = {}
        for topic, message, _ in bag.read_messages(topics=[*REPORT_TOPICS, META_TOPIC]):
            if topic == META_TOPIC:
                meta = json.loads(message.data)
            else:
                rows.add(REPORT_TOPICS[topic][0], message)
    meta.pop("faults", None)  # the status stream's own fault texts are the ones reported
    meta["bag"] = str(path)
    if contact_threshold_n is not None:
        meta["contact_threshold_n"] = float(contact_threshold_n)
        meta["threshold_source"] = "given on the command line"
    return rows.recording(meta)


def append_meta(path: Path, meta: dict[str, Any]) -> None:
    """Appends the session's meta (JSON) to a closed bag, stamped at the bag's end."""
    import genpy
    import rosbag
    from std_msgs.msg import String

    with rosbag.Bag(str(path), "a") as bag:
        end = bag.get_end_time() if bag.get_message_count() else 0.0
        bag.write(META_TOPIC, String(data=json.dumps(meta)), genpy.Time.from_sec(end))


def report_differences(live: dict[str, Any], replayed: dict[str, Any], rel_tolerance: float = 1e-9) -> list[str]:
    """Where two session summaries (SessionSummary.to_json()) differ, as "key: a != b" lines;
    empty when they match. `meta` is left out: it names the files and the runner's settings,
    not what happened."""
    differences: list[str] = []
    _compare("", {k: v for k, v in live.items() if k != "meta"},
             {k: v for k, v in replayed.items() if k != "meta"}, rel_tolerance, differences)
    return differences


def _compare(key: str, a: Any, b: Any, rel_tolerance: float, out: list[str]) -> None:
    if isinstance(a, dict) and isinstance(b, dict):
        for k in sorted(set(a) | set(b)):
            _compare(f"{key}.{k}" if key else str(k), a.get(k, "<missing>"), b.get(k, "<missing>"), rel_tolerance, out)
    elif isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            out.append(f"{key}: {len(a)} entries != {len(b)}")
            return
        for i, (x, y) in enumerate(zip(a, b)):
            _compare(f"{key}[{i}]", x, y, rel_tolerance, out)
    elif isinstance(a, float) and isinstance(b, float) and not isinstance(a, bool):
        if abs(a - b) > rel_tolerance * max(1.0, abs(a), abs(b)):
            out.append(f"{key}: {a!r} != {b!r}")
    elif a != b:
        out.append(f"{key}: {a!r} != {b!r}")


def bag_report_differences(bag_path: Path, recording_path: Path) -> tuple[list[str], dict[str, int]]:
    """How the report of a session's bag differs from the report of its live recording
    (recording.npz), both cut to the time both recorders were listening (common_window);
    returns the differences (empty when they match) and, per stream, how many messages only
    one of them has outside that window (the recorders start and stop at different moments:
    rosbag record subscribes when the launch starts it and stops with the launch)."""
    from hwall_py.session.report import analyse

    live, replayed = Recording.load(recording_path), read_bag(bag_path)
    live_cut, replayed_cut, outside = common_window(live, replayed)
    return report_differences(analyse(live_cut).to_json(), analyse(replayed_cut).to_json()), outside


def common_window(a: Recording, b: Recording) -> tuple[Recording, Recording, dict[str, int]]:
    """Both recordings cut, stream by stream, to the span both hold ([the later first message,
    the earlier last message] of that stream); and per stream the messages cut off."""
    cut_a, cut_b, outside = {}, {}, {}
    for stream in STREAMS:
        ta, tb = getattr(a, stream)["t_s"], getattr(b, stream)["t_s"]
        if len(ta) and len(tb):
            begin, end = max(ta[0], tb[0]), min(ta[-1], tb[-1])
        else:
            begin, end = 0.0, -1.0  # one of them has none: nothing in common
        keep_a, keep_b = (ta >= begin) & (ta <= end), (tb >= begin) & (tb <= end)
        cut_a[stream] = {name: column[keep_a] for name, column in getattr(a, stream).items()}
        cut_b[stream] = {name: column[keep_b] for name, column in getattr(b, stream).items()}
        outside[stream] = int(np.sum(~keep_a) + np.sum(~keep_b))
    return (Recording(meta=dict(a.meta), **cut_a), Recording(meta=dict(b.meta), **cut_b), outside)
