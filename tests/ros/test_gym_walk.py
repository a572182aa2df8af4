#!/usr/bin/python3
"""rostest of the demo's walk through the gym (gym_walk.test): the virtual user (hwall_virtual_user,
tours/gym.yaml) walks the avatar and drives the simulated user; hwall_vr_node makes the targets;
the controller serves them. Checks, once the virtual user has written its touch log:
- every touch of the tour was tried (a reach, then a true contact of the palm with the board or
  the VR side's "not served" said before the reach ended);
- every touch the VR side did not announce as unservable was served (the controller in HOLD or
  DOOR with contact) and its intent lead time is positive (the target came before the hand);
- the door touch swung the door (its status reports a leaf angle);
- no SAFE_STOP at any time."""
import json
import os
import threading
import time
import unittest

import rospy
import rostest
from hwall.msg import HapticStatus


class GymWalkTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("test_gym_walk")
        cls.lock = threading.Lock()
        cls.statuses = []
        rospy.Subscriber("/hwall/status", HapticStatus, cls.on_status, queue_size=1000)
        path = rospy.get_param("~touch_log")
        timeout_s = rospy.get_param("~wall_timeout_s")
        # An earlier run's log must not pass for this one's (the tour takes tens of seconds: the
        # node writes its log at the end, long after this).
        if os.path.isfile(path):
            os.remove(path)
        start = time.monotonic()
        while not os.path.isfile(path):
            assert time.monotonic() - start < timeout_s, f"the virtual user wrote no {path} within {timeout_s} s"
            time.sleep(0.5)
        time.sleep(0.5)  # the writer closes the file
        with open(path, encoding="utf-8") as f:
            cls.log = json.load(f)

    @classmethod
    def on_status(cls, msg):
        with cls.lock:
            cls.statuses.append(msg)

    def test_every_touch_is_served_or_announced(self):
        touches = self.log["touches"]
        self.assertEqual(len(touches), 5, touches)
        for t in touches:
            if t["announced"]:
                continue
            self.assertIsNotNone(t["contact_s"], f"touch {t['index'] + 1} ({t['object_id']}): the hand never touched")
            self.assertTrue(t["served"], f"touch {t['index'] + 1} ({t['object_id']}) was not served and not announced")
            self.assertGreater(t["intent_lead_s"], 0.0, f"touch {t['index'] + 1}: no target before the hand")

    def test_the_door_swung(self):
        with self.lock:
            door = [s for s in self.statuses if s.mode == HapticStatus.DOOR]
        self.assertTrue(door, "the controller never rendered the door")
        self.assertGreater(max(s.door_angle_rad for s in door), 0.05, "the door did not open")

    def test_no_safe_stop(self):
        with self.lock:
            stops = [s for s in self.statuses if s.mode == HapticStatus.SAFE_STOP]
        self.assertFalse(stops, f"SAFE_STOP: {stops[0].fault if stops else ''}")


if __name__ == "__main__":
    rostest.rosrun("hwall", "gym_walk", GymWalkTest)
