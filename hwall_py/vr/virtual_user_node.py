"""hwall_virtual_user: the simulated person of a VR session (hwall_py/vr/virtual_user.py), as a
rospy node. Topics, parameters and timing only.

Parameters (~):
  scene (str, required)               scenes/*.yaml (the VR node's)
  tour (str, required)                tours/*.yaml: the goals in vr_world
  station_in_world ([x, y, yaw_deg], [1.3, 0, 180])  the VR node's station: where the simulator's
                                      user stands (its scenario's start must be there)
  axis_forward, axis_strafe, axis_turn (int, 1, 0, 3)  the /joy axes the VR node reads
  rate_hz (double, 50)                steps per second (sim time)
  end_s (double, 0)                   the session's end (sim s): published as /hwall/session/end_s
                                      and duration_s; the node stops there at the latest; 0: never
  done_margin_s (double, 1.5)         after the tour's last touch, stop this much later
  touch_log_path (str, "")            write the per-touch figures (hwall_py/vr/touch_log.py) here (JSON)
Subscribes /tf (vr_world -> world), /hwall/vr/touch, /hwall/vr/redirection, /hwall/status,
/hwall/sim/truth. Publishes /joy (sensor_msgs/Joy), /hwall/sim/user_command (std_msgs/String:
one scenario action for the simulator's user), /hwall/vr/user_goal (std_msgs/String "INDEX
OBJECT PHASE" on each phase change). Ends itself (rospy shutdown) when the tour is done.
"""

from __future__ import annotations

import json
import math
import threading

import numpy as np


def main() -> int:
    import rospy
    from hwall.msg import HapticStatus, SimTruth
    from sensor_msgs.msg import Joy
    from std_msgs.msg import Float64, String
    from tf2_msgs.msg import TFMessage

    from hwall_py.vr import touch_log as touch_log_module
    from hwall_py.vr.geometry import Pose2
    from hwall_py.vr.scene import SceneError, load_scene
    from hwall_py.vr.touch_log import TouchLog, format_table
    from hwall_py.vr.tour import TourError, load_tour
    from hwall_py.vr.virtual_user import VirtualUser

    rospy.init_node("hwall_virtual_user")
    name = "hwall_virtual_user"
    assert (touch_log_module.MODE_HOLD, touch_log_module.MODE_DOOR) == (HapticStatus.HOLD, HapticStatus.DOOR)
    try:
        scene = load_scene(rospy.get_param("~scene"))
        tour = load_tour(rospy.get_param("~tour"), scene)
        sx, sy, syaw = (float(v) for v in rospy.get_param("~station_in_world", [1.3, 0.0, 180.0]))
    except KeyError as error:
        rospy.logfatal(f"{name}: set ~{error.args[0].lstrip('~')} (scenes/*.yaml, tours/*.yaml)")
        return 1
    except (SceneError, TourError, ValueError, TypeError) as error:
        rospy.logfatal(f"{name}: {error}")
        return 1
    axes_index = [int(rospy.get_param(f"~axis_{k}", d)) for k, d in (("forward", 1), ("strafe", 0), ("turn", 3))]
    rate_hz = float(rospy.get_param("~rate_hz", 50.0))
    end_s = float(rospy.get_param("~end_s", 0.0))
    done_margin_s = float(rospy.get_param("~done_margin_s", 1.5))
    log_path = rospy.get_param("~touch_log_path", "")
    if end_s > 0.0:
        rospy.set_param("/hwall/session/duration_s", end_s)
        rospy.set_param("/hwall/session/end_s", end_s)
    user = VirtualUser(scene, tour, Pose2(sx, sy, math.radians(syaw)))
    log = TouchLog()
    lock = threading.Lock()
    joy_pub = rospy.Publisher("/joy", Joy, queue_size=10)
    command_pub = rospy.Publisher("/hwall/sim/user_command", String, queue_size=100)
    goal_pub = rospy.Publisher("/hwall/vr/user_goal", String, queue_size=10, latch=True)
    rospy.loginfo(f"{name}: tour {tour.source}: {len(tour.touches)} touches in scene '{scene.name}', "
                  f"reaction {tour.reaction_s} s")

    def on_tf(msg):
        for tf in msg.transforms:
            if tf.header.frame_id == "vr_world" and tf.child_frame_id == "world":
                q = tf.transform.rotation
                yaw = math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))
                with lock:
                    user.view.add(tf.header.stamp.to_sec(),
                                  Pose2(tf.transform.translation.x, tf.transform.translation.y, yaw))

    def now():
        return rospy.Time.now().to_sec()

    def on_verdict(msg):
        with lock:
            log.on_verdict(now(), msg.data)

    def on_injected(msg):
        with lock:
            log.on_injected(now(), msg.data)

    def on_status(msg):
        with lock:
            log.on_status(msg.header.stamp.to_sec(), msg.target_id, msg.mode, msg.in_contact, msg.redirection_rad,
                          msg.board_arrived, msg.panel_speed_mps)

    def on_truth(msg):
        p = msg.palm.position
        log.on_truth(msg.header.stamp.to_sec(), msg.in_contact, (p.x, p.y, p.z))  # this callback's thread only

    state = {"phase": None, "done_t": None, "finished": False}

    def finish(reason: str):
        if state["finished"]:
            return
        state["finished"] = True
        with lock:
            figures = log.figures()
        rospy.loginfo(f"{name}: {reason}; per touch:\n" + format_table(figures))
        if log_path:
            with open(log_path, "w", encoding="utf-8") as f:
                json.dump({"tour": tour.source, "touches": [x.to_json() for x in figures]}, f, indent=1)
        rospy.signal_shutdown(reason)

    def on_timer(_event):
        t = now()
        if t <= 0.0 or state["finished"]:
            return
        with lock:
            out = user.step(t)
        axes = [0.0] * (max(axes_index) + 1)
        for i, v in zip(axes_index, out.stick):
            if i >= 0:
                axes[i] = v
        joy = Joy()
        joy.header.stamp = rospy.Time.now()
        joy.axes = axes
        joy.buttons = [0, 0]
        joy_pub.publish(joy)
        for command in out.commands:
            command_pub.publish(String(command))
        key = (out.touch_index, out.phase)
        if key != state["phase"]:
            state["phase"] = key
            obj = tour.touches[out.touch_index].object_id if out.touch_index >= 0 else "-"
            goal_pub.publish(String(f"{out.touch_index} {obj} {out.phase}"))
            with lock:
                log.on_phase(t, out.touch_index, obj, out.phase,
                             out.touch_index >= 0 and tour.touches[out.touch_index].is_door)
            rospy.loginfo(f"{name}: t = {t:.2f} s: touch {out.touch_index + 1} {obj}: {out.phase}")
        if out.phase == "done" and state["done_t"] is None:
            state["done_t"] = t
        if state["done_t"] is not None and t >= state["done_t"] + done_margin_s:
            finish("the tour is done")
        elif end_s > 0.0 and t >= end_s:
            finish(f"end_s {end_s} s reached before the tour's end (touch {user.index + 1} of {len(tour.touches)})")

    rospy.Subscriber("/tf", TFMessage, on_tf, queue_size=100)
    rospy.Subscriber("/hwall/vr/touch", String, on_verdict, queue_size=100)
    rospy.Subscriber("/hwall/vr/redirection", Float64, on_injected, queue_size=100)
    rospy.Subscriber("/hwall/status", HapticStatus, on_status, queue_size=1000)
    rospy.Subscriber("/hwall/sim/truth", SimTruth, on_truth, queue_size=2000, tcp_nodelay=True)
    rospy.Timer(rospy.Duration(1.0 / rate_hz), on_timer)
    rospy.spin()
    return 0
