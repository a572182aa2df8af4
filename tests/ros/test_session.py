#!/usr/bin/python3
"""rostest of a short haptic session (sessions/short.yaml on the simulated rig, see
session.test): the simulator, the haptic controller and the scripted target source run the
whole session while this test records /hwall/status, /hwall/target and /hwall/sim/truth.
In the pause between the two touches it sends bad targets itself (a NaN contact point, then
a wrong frame_id). Then it checks the outcomes:
- the reachable wall: APPROACH then HOLD, the board arrived before the hand touched it, the
  estimated peak push within a few newtons of the true one, out of HOLD after the release;
- the unreachable wall: reachable false, mode UNREACHABLE, the board stays and the hand
  meets air;
- the bad targets are rejected with a fault text saying why, and the board stays;
- no SAFE_STOP at any time.
Time windows come from the session the target source publishes (/hwall/session/targets)."""
import math
import threading
import time
import unittest

import rospy
import rostest
from hwall.msg import HapticStatus, HapticTarget, SimTruth
from rosgraph_msgs.msg import Log

# The modes from the generated message (msg/HapticStatus.msg; the controller node
# static_asserts its Mode enum against the same constants).
MODE_NAMES = {getattr(HapticStatus, name): name
              for name in ("IDLE", "APPROACH", "HOLD", "DOOR", "UNREACHABLE", "SAFE_STOP")}
IDLE, APPROACH, HOLD, DOOR, UNREACHABLE, SAFE_STOP = (HapticStatus.IDLE, HapticStatus.APPROACH, HapticStatus.HOLD,
                                                      HapticStatus.DOOR, HapticStatus.UNREACHABLE,
                                                      HapticStatus.SAFE_STOP)
BAD_TARGET_ID = 999          # the test's own targets, told apart from the source's
FORCE_TOLERANCE_N = 3.0      # estimated vs true peak push
STILL_TOLERANCE_M = 0.01     # "the board does not move"
SMOOTHING_S = 0.02           # the true force's contact spikes are averaged over this window


def distance(a, b):
    return math.sqrt((a.x - b.x) ** 2 + (a.y - b.y) ** 2 + (a.z - b.z) ** 2)


class SessionTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("test_session")
        cls.lock = threading.Lock()
        cls.statuses, cls.targets, cls.truths, cls.errors = [], [], [], []
        rospy.Subscriber("/hwall/status", HapticStatus, cls.on_status, queue_size=1000)
        rospy.Subscriber("/hwall/target", HapticTarget, cls.on_target, queue_size=1000)
        rospy.Subscriber("/hwall/sim/truth", SimTruth, cls.on_truth, queue_size=5000)
        rospy.Subscriber("/rosout", Log, cls.on_log, queue_size=100)
        cls.bad_pub = rospy.Publisher("/hwall/target", HapticTarget, queue_size=10)
        cls.wall_timeout_s = rospy.get_param("~wall_timeout_s")
        cls.wait_for(lambda: rospy.has_param("/hwall/session/targets"), 30.0, "the target source's session")
        cls.duration_s = rospy.get_param("/hwall/session/duration_s")
        cls.windows = {int(t["id"]): (t["start_s"], t["end_s"]) for t in rospy.get_param("/hwall/session/targets")}
        assert sorted(cls.windows) == [1, 2], cls.windows
        # The pause between the touches: the first's end to the second's start.
        gap_start, gap_end = cls.windows[1][1], cls.windows[2][0]
        assert gap_end - gap_start > 1.5, "the session must leave 1.5 s between its touches"
        t0 = gap_start + 0.4
        cls.nan_window = (t0, t0 + 0.3)
        cls.frame_window = (t0 + 0.4, t0 + 0.7)
        cls.send_bad_targets(cls.nan_window, cls.nan_target())
        cls.send_bad_targets(cls.frame_window, cls.wrong_frame_target())
        cls.wait_for(lambda: cls.sim_time() >= cls.duration_s, cls.wall_timeout_s, "the end of the session")

    # -- recording ---------------------------------------------------------------------
    @classmethod
    def on_status(cls, msg):
        with cls.lock:
            cls.statuses.append(msg)

    @classmethod
    def on_target(cls, msg):
        if msg.target_id != BAD_TARGET_ID:
            with cls.lock:
                cls.targets.append(msg)

    @classmethod
    def on_truth(cls, msg):
        with cls.lock:
            cls.truths.append(msg)

    @classmethod
    def on_log(cls, msg):
        if msg.level >= Log.ERROR and "hwall_controller_node" in msg.msg:
            with cls.lock:
                cls.errors.append(msg.msg)

    @classmethod
    def sim_time(cls):
        with cls.lock:
            return cls.truths[-1].header.stamp.to_sec() if cls.truths else -1.0

    @staticmethod
    def wait_for(predicate, wall_timeout_s, what):
        deadline = time.monotonic() + wall_timeout_s
        while not predicate():
            if time.monotonic() > deadline:
                raise AssertionError("timed out (%.0f s of wall time) waiting for %s" % (wall_timeout_s, what))
            time.sleep(0.005)

    # -- the bad targets -----------------------------------------------------------------
    @staticmethod
    def nan_target():
        msg = HapticTarget()
        msg.header.frame_id = "iiwa_link_0"
        msg.kind = HapticTarget.STATIC_WALL
        msg.target_id = BAD_TARGET_ID
        msg.contact_point_m.x = float("nan")
        msg.contact_point_m.y = 0.0
        msg.contact_point_m.z = 0.4
        return msg

    @staticmethod
    def wrong_frame_target():
        msg = HapticTarget()
        msg.header.frame_id = "world"
        msg.kind = HapticTarget.STATIC_WALL
        msg.target_id = BAD_TARGET_ID
        msg.contact_point_m.x = 0.8  # a fine, reachable point, but in the wrong frame
        msg.contact_point_m.y = 0.0
        msg.contact_point_m.z = 1.3
        return msg

    @classmethod
    def send_bad_targets(cls, window, msg):
        """Publishes msg every 2 ms of wall time while the sim time is inside window: faster
        than the source's 100 Hz, so that most statuses come after a bad target."""
        cls.wait_for(lambda: cls.sim_time() >= window[0], cls.wall_timeout_s, "sim time %.2f s" % window[0])
        while cls.sim_time() < window[1]:
            cls.bad_pub.publish(msg)
            time.sleep(0.002)

    # -- helpers -----------------------------------------------------------------------
    def statuses_between(self, t0, t1):
        with self.lock:
            return [s for s in self.statuses if t0 <= s.header.stamp.to_sec() <= t1]

    def truths_between(self, t0, t1):
        with self.lock:
            return [m for m in self.truths if t0 <= m.header.stamp.to_sec() <= t1]

    def assert_board_still(self, statuses, what):
        self.assertTrue(statuses, "no status during " + what)
        start = statuses[0].panel_pose.position
        moved = max(distance(s.panel_pose.position, start) for s in statuses)
        self.assertLess(moved, STILL_TOLERANCE_M, "the board moved %.1f mm during %s" % (moved * 1e3, what))

    def modes(self, statuses):
        return [MODE_NAMES[s.mode] for s in statuses]

    # -- the tests -------------------------------------------------------------------------
    def test_the_session_ran_and_never_stopped(self):
        with self.lock:
            statuses = list(self.statuses)
        self.assertGreater(len(statuses), 0.8 * 100.0 * self.duration_s, "status at 100 Hz of sim time")
        stops = [(s.header.stamp.to_sec(), s.fault) for s in statuses if s.mode == SAFE_STOP]
        self.assertEqual(len(stops), 0, "SAFE_STOP in %d statuses, the first at %s" % (len(stops), stops[:1]))
        with self.lock:
            source = [t for t in self.targets if t.header.frame_id == "iiwa_link_0"]
        self.assertEqual(sorted({t.target_id for t in source if t.kind != HapticTarget.NONE}), [1, 2])

    def test_reachable_touch(self):
        start, end = self.windows[1]
        statuses = [s for s in self.statuses_between(start, end) if s.target_id == 1]
        modes = self.modes(statuses)
        self.assertIn("APPROACH", modes)
        self.assertIn("HOLD", modes[modes.index("APPROACH"):], "APPROACH then HOLD: %s" % sorted(set(modes)))
        self.assertTrue(all(s.reachable for s in statuses))
        # The hand's first touch (truth) comes after the board is at rest at its goal.
        touches = [m for m in self.truths_between(start, end) if m.in_contact]
        self.assertTrue(touches, "the hand never touched the board")
        t_touch = touches[0].header.stamp.to_sec()
        before = [s for s in statuses if s.header.stamp.to_sec() < t_touch]
        self.assertTrue(before, "no status before the touch")
        self.assertTrue(before[-1].board_arrived,
                        "the board had not arrived %.3f s before the touch at %.3f s (mode %s, %.1f mm from "
                        "its reference)" % (t_touch - before[-1].header.stamp.to_sec(), t_touch,
                                            MODE_NAMES[before[-1].mode],
                                            1e3 * distance(before[-1].panel_pose.position,
                                                           before[-1].panel_reference.position)))
        waiting = 0
        while waiting < len(before) and before[-1 - waiting].board_arrived:
            waiting += 1
        # Peak push: the estimate (controller) against the truth (simulator).
        true_peak = self.smoothed_peak_push(self.truths_between(start, end))
        est_peak = max(s.normal_force_n for s in statuses)
        print("reachable touch: board at rest in place %.3f s before the hand; peak push %.2f N estimated, "
              "%.2f N true" % (t_touch - before[-waiting].header.stamp.to_sec(), est_peak, true_peak))
        self.assertGreater(true_peak, 15.0, "the scripted 20 N push did not reach the board")
        self.assertLess(abs(est_peak - true_peak), FORCE_TOLERANCE_N,
                        "estimated peak %.2f N, true %.2f N" % (est_peak, true_peak))
        # After the release the board is out of HOLD: back to APPROACH (same wall) or IDLE.
        last_touch = touches[-1].header.stamp.to_sec()
        after = self.statuses_between(last_touch + 0.3, end + 0.3)
        self.assertTrue(after, "no status after the release")
        self.assertIn(MODE_NAMES[after[-1].mode], ("APPROACH", "IDLE"), "mode after the release")
        self.assertFalse(after[-1].in_contact)

    @staticmethod
    def smoothed_peak_push(truths):
        """Largest push into the board (-z of the true panel-frame force), averaged over
        SMOOTHING_S of consecutive samples."""
        pushes = [(m.header.stamp.to_sec(), -m.contact_wrench_panel.force.z) for m in truths]
        best, window, total = 0.0, [], 0.0
        for t, f in pushes:
            window.append((t, f))
            total += f
            while window[0][0] < t - SMOOTHING_S:
                total -= window.pop(0)[1]
            best = max(best, total / len(window))
        return best

    def test_unreachable_touch(self):
        start, end = self.windows[2]
        statuses = [s for s in self.statuses_between(start, end) if s.target_id == 2]
        self.assertTrue(statuses, "no status for the unreachable wall")
        reachable = [s.header.stamp.to_sec() for s in statuses if s.reachable]
        self.assertEqual(len(reachable), 0, "reachable true at t = %s" % reachable[:3])
        wrong = [(s.header.stamp.to_sec(), MODE_NAMES[s.mode]) for s in statuses if s.mode != UNREACHABLE]
        self.assertEqual(len(wrong), 0, "mode must be UNREACHABLE, not (t, mode) %s" % wrong[:3])
        self.assert_board_still(self.statuses_between(start, end), "the unreachable touch")
        touches = [m.header.stamp.to_sec() for m in self.truths_between(start, end) if m.in_contact]
        self.assertEqual(len(touches), 0, "the hand must meet air, not the board (touched at %s)" % touches[:1])

    def test_bad_targets_are_rejected_and_the_board_stays(self):
        for window, what, text in ((self.nan_window, "the NaN target", "NaN"),
                                   (self.frame_window, "the wrong frame_id", "frame_id 'world'")):
            statuses = self.statuses_between(*window)
            faults = [s.fault for s in statuses if text in s.fault]
            self.assertTrue(faults, "no status names %s (%r); faults seen: %s"
                            % (what, text, sorted({s.fault for s in statuses})))
            self.assertEqual(set(self.modes(statuses)), {"IDLE"}, "%s must leave the controller IDLE" % what)
            self.assert_board_still(statuses, what)
        with self.lock:
            named = [e for e in self.errors if "frame_id 'world'" in e and "iiwa_link_0" in e]
        self.assertTrue(named, "the controller must log the wrong frame by name: %s" % self.errors[:5])


if __name__ == "__main__":
    rostest.rosrun("hwall", "session", SessionTest)
