"""Per-touch figures of a virtual user's tour (the demo's VR table), from what happened:

- the virtual user's phases (which touch, which object, walk .. lower, with times);
- the VR side's verdicts (/hwall/vr/touch: "serving ID", "waiting: ID: ...", "not served: ID: ...");
- its cumulative injected avatar turn (/hwall/vr/redirection, rad);
- the controller's statuses (target id, mode, in_contact, redirection_rad);
- the simulator's true palm contact with the board (/hwall/sim/truth in_contact).

Per touch (ROS-free, so that a test can feed it):
  contact_s       the first true contact from the reach's start to the release's end (nan: none)
  served          the hand touched the board (a true contact) and the controller rendered it (a
                  status in HOLD with in_contact; a door's in DOOR), from the reach's start to the
                  release's end
  announced       the VR side's last word on the object before the reach ended was "not served:
                  <object>: ..." (it knew in advance that the touch would not be served)
  intent_lead_s   contact - the last "serving <object>" verdict not followed by another verdict
                  before contact (0 when the VR side was not serving the object at contact)
  redirection_deg the VR side's injected avatar turn from the touch's walk start to contact (or
                  to the release's end without contact)
  residual_deg    |the controller's redirection_rad| at contact (the wall's yaw left off its sample)
  board_first     the board was in place before the hand: the controller's last status before
                  contact reported board_arrived (at rest within 2 mm of its goal) for the target
                  it held at contact
  board_lead_s    how long before contact the board had been in place (arrived, same target,
                  uninterrupted); 0 when it was not
  hand_mps        the palm's true speed at contact (the simulator's truth, over the last 20 ms)
  board_mps       the board's measured speed at contact (the controller's panel_speed_mps)
"""

from __future__ import annotations

import bisect
import dataclasses
import math

MODE_HOLD, MODE_DOOR = 2, 3  # hwall/HapticStatus (the node checks them against the message)


@dataclasses.dataclass
class TouchFigures:
    index: int
    object_id: str
    contact_s: float = math.nan
    served: bool = False
    announced: bool = False
    intent_lead_s: float = 0.0
    redirection_deg: float = math.nan
    residual_deg: float = math.nan
    board_first: bool = False
    board_lead_s: float = 0.0
    hand_mps: float = math.nan
    board_mps: float = math.nan

    def to_json(self) -> dict:
        return {k: (None if isinstance(v, float) and not math.isfinite(v) else v)
                for k, v in dataclasses.asdict(self).items()}


class TouchLog:
    def __init__(self):
        self.phases: list[tuple[float, int, str, str]] = []  # t, touch index, object, phase
        self.doors: set[int] = set()  # the touches of a door
        self.verdicts: list[tuple[float, str]] = []
        self.injected: list[tuple[float, float]] = []
        # t, target, mode, contact, redirection, board arrived, board speed
        self.statuses: list[tuple[float, int, int, bool, float, bool, float]] = []
        self.contacts: list[float] = []  # onsets of true contact
        self.contact_speeds: list[float] = []  # the palm's speed at each onset (nan: unknown)
        self._in_contact = False
        self._palm: list[tuple[float, tuple]] = []  # the last true palm positions (t, xyz)

    def on_phase(self, t_s: float, index: int, object_id: str, phase: str, is_door: bool = False) -> None:
        self.phases.append((t_s, index, object_id, phase))
        if is_door:
            self.doors.add(index)

    def on_verdict(self, t_s: float, text: str) -> None:
        self.verdicts.append((t_s, text))

    def on_injected(self, t_s: float, total_rad: float) -> None:
        self.injected.append((t_s, total_rad))

    def on_status(self, t_s: float, target_id: int, mode: int, in_contact: bool, redirection_rad: float,
                  board_arrived: bool = False, panel_speed_mps: float = math.nan) -> None:
        self.statuses.append((t_s, int(target_id), int(mode), bool(in_contact), float(redirection_rad),
                              bool(board_arrived), float(panel_speed_mps)))

    def on_truth(self, t_s: float, in_contact: bool, p_palm_m=None) -> None:
        if p_palm_m is not None:
            self._palm.append((t_s, tuple(float(v) for v in p_palm_m)))
            while self._palm[0][0] < t_s - 0.02 - 1e-9:  # the last 20 ms only
                self._palm.pop(0)
        if in_contact and not self._in_contact:
            self.contacts.append(t_s)
            speed = math.nan
            if len(self._palm) >= 2 and self._palm[-1][0] > self._palm[0][0]:
                (t0, a), (t1, b) = self._palm[0], self._palm[-1]
                speed = math.dist(a, b) / (t1 - t0)
            self.contact_speeds.append(speed)
        self._in_contact = bool(in_contact)

    @staticmethod
    def _at(series, t_s):
        times = [s[0] for s in series]
        i = bisect.bisect_right(times, t_s) - 1
        return series[i] if i >= 0 else None

    def figures(self) -> list[TouchFigures]:
        touches: dict[int, dict] = {}
        for t, index, obj, phase in self.phases:
            if index >= 0:  # -1: the tour is done
                touches.setdefault(index, {"object": obj})[phase] = t
        out = []
        end_of_log = max([p[0] for p in self.phases] + [s[0] for s in self.statuses] + [0.0])
        for index in sorted(touches):
            d = touches[index]
            f = TouchFigures(index, d["object"])
            start = d.get("walk", d.get("settle", math.nan))
            reach = d.get("reach", math.nan)
            end = d.get("lower", end_of_log)
            if math.isnan(reach):
                out.append(f)
                continue
            f.contact_s = next((c for c in self.contacts if reach <= c <= end), math.nan)
            modes = (MODE_DOOR,) if index in self.doors else (MODE_HOLD,)
            f.served = not math.isnan(f.contact_s) and any(
                reach <= s[0] <= end and s[3] and s[2] in modes for s in self.statuses)
            about = [v for t, v in self.verdicts if start <= t <= d.get("push", end) and
                     (v == f"serving {f.object_id}" or v.startswith((f"waiting: {f.object_id}:",
                                                                     f"not served: {f.object_id}:")))]
            f.announced = bool(about) and about[-1].startswith("not served")
            if not math.isnan(f.contact_s):
                last = self._at(self.verdicts, f.contact_s)
                if last is not None and last[1] == f"serving {f.object_id}":
                    f.intent_lead_s = f.contact_s - last[0]
                f.hand_mps = self.contact_speeds[self.contacts.index(f.contact_s)] \
                    if len(self.contact_speeds) == len(self.contacts) else math.nan
                status = self._at(self.statuses, f.contact_s)
                if status is not None:
                    f.residual_deg = abs(math.degrees(status[4]))
                    f.board_mps = status[6]
                    f.board_first = status[5]
                    if f.board_first:
                        i = bisect.bisect_right([s[0] for s in self.statuses], f.contact_s) - 1
                        while i > 0 and self.statuses[i - 1][5] and self.statuses[i - 1][1] == status[1]:
                            i -= 1
                        f.board_lead_s = f.contact_s - self.statuses[i][0]
            until = f.contact_s if not math.isnan(f.contact_s) else end
            a, b = self._at(self.injected, start), self._at(self.injected, until)
            if b is not None:
                f.redirection_deg = math.degrees(b[1] - (a[1] if a is not None else 0.0))
            out.append(f)
        return out


def format_table(figures: list[TouchFigures]) -> str:
    lines = [f"{'#':>3} {'object':<14}{'served':>7}{'announced':>10}{'lead s':>8}{'redir deg':>10}{'resid deg':>10}"
             f"{'board first':>12}{'board lead s':>13}{'hand m/s':>9}{'board m/s':>10}"]
    for f in figures:
        def num(v, fmt):
            return format(v, fmt) if isinstance(v, float) and math.isfinite(v) else "-"
        lines.append(f"{f.index + 1:>3} {f.object_id:<14}{'yes' if f.served else 'no':>7}"
                     f"{'yes' if f.announced else 'no':>10}{num(f.intent_lead_s, '.2f'):>8}"
                     f"{num(f.redirection_deg, '+.1f'):>10}{num(f.residual_deg, '.1f'):>10}"
                     f"{'yes' if f.board_first else 'no':>12}{num(f.board_lead_s, '.2f'):>13}"
                     f"{num(f.hand_mps, '.2f'):>9}{num(f.board_mps, '.3f'):>10}")
    return "\n".join(lines)
