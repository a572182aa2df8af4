#!/usr/bin/python3
"""rostest of hwall_tracker_node on the simulated rig (tracker_node.test): every /hwall/user
message comes from the tracker (not the simulator's truth, which tracking:=camera moves to
/hwall/sim/user_truth), in the base frame, with a confidence in [0, 1]; one message per camera
frame; during the reach and push the tracked palm and head are where /hwall/sim/truth has
them; the segmented user cloud is published in the base frame."""
import bisect
import math
import threading
import time
import unittest

import rospy
import rostest
from sensor_msgs.msg import PointCloud2

from hwall.msg import SimTruth, UserState


class TrackerNodeTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("test_tracker_node")
        cls.lock = threading.Lock()
        cls.users, cls.truths, cls.clouds, cls.points, cls.side_truth = [], [], [], [], []
        rospy.Subscriber("/hwall/user", UserState, cls.on_user, queue_size=1000)
        rospy.Subscriber("/hwall/sim/truth", SimTruth, cls.append(cls.truths), queue_size=10000)
        rospy.Subscriber("/hwall/sim/user_truth", UserState, cls.append(cls.side_truth), queue_size=1000)
        rospy.Subscriber("/camera/depth/points", PointCloud2, cls.on_cloud, queue_size=100)
        rospy.Subscriber("/tracker/user_points", PointCloud2, cls.append(cls.points), queue_size=100)

    @classmethod
    def append(cls, into):
        def callback(msg):
            with cls.lock:
                into.append(msg)
        return callback

    @classmethod
    def on_user(cls, msg):
        with cls.lock:
            cls.users.append((msg, msg._connection_header.get("callerid", "?")))

    @classmethod
    def on_cloud(cls, msg):
        with cls.lock:
            cls.clouds.append(msg.header.stamp.to_sec())  # the stamps only

    def wait_until_sim_time(self, seconds, wall_timeout_s=150.0):
        deadline = time.monotonic() + wall_timeout_s
        while time.monotonic() < deadline:
            with self.lock:
                if self.truths and self.truths[-1].header.stamp.to_sec() >= seconds:
                    return
            time.sleep(0.05)
        self.fail("the simulator did not reach %.1f s of sim time" % seconds)

    def test_tracks_the_simulated_user(self):
        # reach_and_push_wall.yaml: the reach starts at 2.15 s, the push ends at 4.35 s.
        self.wait_until_sim_time(4.6)
        with self.lock:
            users, truths = list(self.users), list(self.truths)
            clouds, points, side = list(self.clouds), list(self.points), list(self.side_truth)
        self.assertGreater(len(users), 10, "too few /hwall/user messages")
        self.assertEqual({caller for _, caller in users}, {"/tracker"}, "only the tracker publishes /hwall/user")
        self.assertGreater(len(side), 0, "the simulator's truth is on /hwall/sim/user_truth")
        for msg, _ in users:
            self.assertEqual(msg.header.frame_id, "iiwa_link_0")
            self.assertTrue(0.0 <= msg.confidence <= 1.0)
        # At most one message per camera frame (a busy machine drops clouds: no rate asserted).
        # Counted against the frames the camera published over the messages' span, from its
        # period (the smallest gap between the clouds this test received), not against the
        # clouds this test's own subscriber happened to receive: it connects later than the
        # tracker and can miss one (colcon test: 131 messages for 130 clouds seen).
        self.assertGreater(len(clouds), 2, "too few camera clouds received")
        cloud_period_s = min(b - a for a, b in zip(clouds, clouds[1:]) if b > a)
        user_stamps = sorted(msg.header.stamp.to_sec() for msg, _ in users)
        frames = (user_stamps[-1] - user_stamps[0]) / cloud_period_s + 2  # + the first frame and stamp jitter
        self.assertLessEqual(len(users), frames, "more /hwall/user messages than camera frames")
        # During the reach's second half, the push and the hold the hand is out: tracked, and
        # where the truth is (the truth's stamp nearest the message's).
        stamps = [t.header.stamp.to_sec() for t in truths]
        errors, head_errors, window = [], [], 0
        for msg, _ in users:
            t = msg.header.stamp.to_sec()
            if not 2.6 <= t <= 4.3:
                continue
            window += 1
            if msg.confidence <= 0.0:
                continue
            k = min(bisect.bisect_left(stamps, t), len(stamps) - 1)
            truth = truths[k]
            errors.append(math.dist((msg.palm_m.x, msg.palm_m.y, msg.palm_m.z),
                                    (truth.palm.position.x, truth.palm.position.y, truth.palm.position.z)))
            head_errors.append(math.dist((msg.head_m.x, msg.head_m.y, msg.head_m.z),
                                         (truth.head.position.x, truth.head.position.y, truth.head.position.z)))
        self.assertGreater(window, 5)
        self.assertGreaterEqual(len(errors), 0.9 * window, "tracked in %d of %d frames" % (len(errors), window))
        rms = math.sqrt(sum(e * e for e in errors) / len(errors))
        head_rms = math.sqrt(sum(e * e for e in head_errors) / len(head_errors))
        self.assertLess(rms, 0.03, "palm rms %.1f mm" % (1e3 * rms))
        self.assertLess(head_rms, 0.04, "head rms %.1f mm" % (1e3 * head_rms))
        self.assertGreater(len(points), 0)
        self.assertEqual(points[-1].header.frame_id, "iiwa_link_0")


if __name__ == "__main__":
    rostest.rosrun("hwall", "tracker_node", TrackerNodeTest)
