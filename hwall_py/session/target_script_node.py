"""hwall_target_script: a timed list of targets on /hwall/target (robot.launch targets:=script;
the file format and its checks: hwall_py/session/target_script.py). Topics, parameters and timing
only.

Parameters (~): script (str, required) the YAML file; rate_hz (double, 100) /hwall/target this
often while a target is active (the controller's target_timeout_s is 0.5 s), and once NONE at each
change. Time is the node's own since its start (the ROS clock: the wall's on the real robot).
Publishes /hwall/target (hwall/HapticTarget, frame iiwa_link_0). After the last target it sends
NONE (the board holds where it is) and ends.
"""

from __future__ import annotations

BASE_FRAME = "iiwa_link_0"
KNOWN = {"script", "rate_hz"}


def main() -> int:
    import rospy
    from hwall.msg import HapticTarget

    from hwall_py.session.target_script import active_target, load_script, script_end_s

    rospy.init_node("hwall_target_script")
    name = rospy.get_name()
    unknown = {k.split("/")[-1] for k in rospy.get_param_names() if k.startswith(name + "/")} - KNOWN
    if unknown:
        rospy.logfatal(f"{name}: unknown parameter(s) {sorted(unknown)}; known: {sorted(KNOWN)}")
        return 1
    if not rospy.has_param("~script"):
        rospy.logfatal(f"{name}: ~script is not set; give a target script (e.g. sessions/robot_bringup.yaml)")
        return 1
    rate_hz = float(rospy.get_param("~rate_hz", 100.0))
    if not 1.0 <= rate_hz <= 1000.0:
        rospy.logfatal(f"{name}: ~rate_hz = {rate_hz} is outside 1 .. 1000 Hz (100 suits the controller)")
        return 1
    try:
        targets = load_script(rospy.get_param("~script"))
    except ValueError as e:
        rospy.logfatal(f"{name}: {e}")
        return 1
    pub = rospy.Publisher("/hwall/target", HapticTarget, queue_size=10, latch=False)
    end_s = script_end_s(targets)
    while rospy.Time.now().to_sec() == 0.0 and not rospy.is_shutdown():  # a /clock not yet running
        rospy.sleep(0.01)
    t0 = rospy.Time.now().to_sec()
    rospy.loginfo(f"{name}: {len(targets)} targets over {end_s:.1f} s")
    last = "start"
    rate = rospy.Rate(rate_hz)
    while not rospy.is_shutdown():
        t = rospy.Time.now().to_sec() - t0
        target = active_target(targets, t)
        msg = HapticTarget()
        msg.header.stamp = rospy.Time.now()
        msg.header.frame_id = BASE_FRAME
        if target is None:
            msg.kind = HapticTarget.NONE
        else:
            msg.kind = HapticTarget.DOOR if target.kind == "door" else HapticTarget.STATIC_WALL
            msg.target_id = target.target_id
            msg.wall_yaw_rad = target.yaw_rad
            msg.sample_index = -1
            msg.contact_point_m.x, msg.contact_point_m.y, msg.contact_point_m.z = target.p_BaseContact_m
            msg.hinge_point_m.x, msg.hinge_point_m.y, msg.hinge_point_m.z = target.p_BaseHinge_m
            msg.door_width_m = target.door_width_m
            msg.door_stiffness_n_per_m = target.door_stiffness_N_per_m
            msg.door_damping_n_s_per_m = target.door_damping_Ns_per_m
        now = "none" if target is None else f"{target.kind} {target.target_id}"
        if now != last:
            rospy.loginfo(f"{name}: t = {t:.2f} s: {now}")
            last = now
            pub.publish(msg)
        elif target is not None:
            pub.publish(msg)
        if t >= end_s:
            pub.publish(msg)  # NONE: the board holds where it is
            rospy.loginfo(f"{name}: script over at t = {t:.2f} s; the board holds where it is")
            return 0
        try:
            rate.sleep()
        except rospy.ROSInterruptException:
            return 0
    return 0
