"""The VR side's figures over a seeded population of simulated walks and reaches in the gym
(hwall_py/vr/walk_sim.py: walk to a wall or door, stop, reach; glances elsewhere in half of
them), run through VrSide (the node's code) with the shipped 15 deg map.

Prints `name: value` lines:
  intent_lead_s_p05 / _p50        time from the first intent of the right face (uninterrupted to
                                  contact) to contact, every touch; 0 when wrong at contact (>= 0.5)
  intent_accuracy_pct             touches whose first intent named the right face (goal >= 98)
  target_lead_s_p05               the same for the published target, over the servable touches
                                  (0 for one not served)
  target_accuracy_pct             servable touches whose first published target was the right face
  palm_only_*                     the same without gaze (the baseline)
  redirection_deg_p95             the redirection each touch needs (the snap): its wall's yaw at
                                  contact in the run without redirection, to the 15 deg samples (<= 7.5)
  redirection_deg_p95_2p5deg_map  the same to 2.5 deg samples over -45..45 (<= 1.25)
  redirection_injected_deg_p95 / _max   |the avatar's net injected turn| per touch, start to contact
                                  (more than the snap: the stick's steering undoes some of it)
  walls_beyond_the_yaw_range_pct  touches whose wall stood more than 52.5 deg off (no sample near)
  redirection_residual_deg_p95    |wall yaw - sample| at contact (the turn not yet hidden)
  no_redirection_residual_deg_p95 the same without redirection (the baseline: the full snap)
  rotation_gain_violations        steps whose injected turn left Steinicke et al. 2010's thresholds,
                                  checked from the avatar's yaw independently of the redirector (0)
  targets_refused / door_targets_refused   steps whose target (any / a door's) the controller would
                                  refuse: hwall::control::validateTarget through _core with
                                  launch_ros1/config/controller.yaml and the map (0); and the door
                                  episodes with at least one (door_episodes_refused, of door_episodes)
  touches_servable_pct            touches whose redirected point is in the map
  touches_served_pct              of those, touches with the right target at contact (>= 95)
  unservable_announced_pct        of the unservable ones, said before contact
  unserved_touches, unserved_announced   touches without the right target at contact (servable or
                                  not), and how many of them the VR side said "not served" for first
  gym_walk_touches_served_pct     the demo's walk through the gym on the simulated rig (make demo:
                                  the virtual user, the VR node, the controller, DART), read from its
                                  touch log (--demo-log, default build/demo/vr_touches.json; skipped
                                  when there is none): touches served, of those not announced
                                  unservable, and of all
  episodes, seconds               (the machine is shared: seconds is indicative only)

Usage: python bench/vr_intent.py [--episodes N] [--seed S] [--demo-log build/demo/vr_touches.json]
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time

import numpy as np

ROOT = os.path.normpath(os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
sys.path.insert(0, ROOT)

from hwall_py.maps import Grid1D, sphere_map  # noqa: E402
from hwall_py.maps.reachability import ReachabilityMap  # noqa: E402
from hwall_py.vr.geometry import wrap_angle  # noqa: E402
from hwall_py.vr.intent import IntentConfig, IntentKind  # noqa: E402
from hwall_py.vr.scene import load_scene, shipped_scene_path  # noqa: E402
from hwall_py.vr.vr_side import VrSide  # noqa: E402
from hwall_py.vr.walk_sim import make_episode, run_episode  # noqa: E402

MAP = os.path.join(ROOT, "maps", "iiwa7_board_roll_fixed.hwmap")


CONTROLLER_YAML = os.path.join(ROOT, "launch_ros1", "config", "controller.yaml")


def controller_check():
    """A target -> bool: does the controller take it (its own validateTarget, through _core)?"""
    import yaml

    from hwall_py.bridge.controller_rules import controller_validator

    with open(CONTROLLER_YAML, encoding="utf-8") as f:
        validator = controller_validator(yaml.safe_load(f), MAP)

    def check(t) -> bool:
        verdict = validator.validate(int(t.kind), t.wall_yaw_rad, t.sample_index, *t.contact_point_m,
                                     *t.hinge_point_m, t.door_width_m, t.door_stiffness_n_per_m,
                                     t.door_damping_n_s_per_m)
        return verdict[0] == 0

    return check


def population(reach_map, scene, seed: int, episodes: int, target_check=None, **vr_kwargs):
    rng = np.random.default_rng(seed)
    outcomes = []
    for _ in range(episodes):
        vr = VrSide(scene, reach_map, **vr_kwargs)
        ep = make_episode(vr, rng)
        outcomes.append(run_episode(vr, ep, np.random.default_rng(rng.integers(1 << 31)), target_check=target_check))
    return outcomes


def pct(x) -> float:
    return 100.0 * float(np.mean(x)) if len(x) else math.nan


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--episodes", type=int, default=200)
    parser.add_argument("--seed", type=int, default=14)
    parser.add_argument("--demo-log", default=os.path.join(ROOT, "build", "demo", "vr_touches.json"),
                        help="the demo's touch log (make demo writes it)")
    args = parser.parse_args()
    t0 = time.perf_counter()
    reach_map = ReachabilityMap.load(MAP)
    scene = load_scene(shipped_scene_path("gym"))

    full = population(reach_map, scene, args.seed, args.episodes, target_check=controller_check())
    palm = population(reach_map, scene, args.seed, args.episodes, intent_config=IntentConfig(use_gaze=False))
    fixed = population(reach_map, scene, args.seed, args.episodes, redirect=False)

    def leads(outs):
        return np.array([o.intent_lead_s for o in outs if not math.isnan(o.contact_t_s)])

    def accuracy(outs):
        return pct([o.first_intent_id == o.episode.object_id for o in outs if not math.isnan(o.contact_t_s)])

    def target_leads(outs):
        return np.array([o.lead_s for o in outs if not math.isnan(o.contact_t_s) and o.servable])

    def target_accuracy(outs):
        return pct([o.first_target_id == o.episode.object_id for o in outs
                    if not math.isnan(o.contact_t_s) and o.servable])

    contacts = [o for o in full if not math.isnan(o.contact_t_s)]
    servable = [o for o in contacts if o.servable]
    unservable = [o for o in contacts if not o.servable]
    injected = np.array([o.injected_deg for o in contacts])
    # The turn each touch needs: its wall's yaw at contact in the run without redirection, snapped
    # to the shipped map's samples and to 2.5 deg samples over the same range (snapping depends on
    # the samples only).
    yaw_fixed = np.array([o.contact_wall_yaw_base_rad for o in fixed if not math.isnan(o.contact_t_s)])
    samples_2p5 = np.radians(np.arange(-45.0, 45.0 + 1e-9, 2.5))
    fine = ReachabilityMap.from_contents(sphere_map((0.5, 0.0, 0.4), 0.5, samples_2p5, Grid1D(0.0, 0.05, 20),
                                                    Grid1D(0.0, 0.05, 20)))
    need_15 = np.abs(np.degrees(np.asarray(reach_map.snap(yaw_fixed).redirection_rad)))
    need_2p5 = np.abs(np.degrees(np.asarray(fine.snap(yaw_fixed).redirection_rad)))
    outside = pct(np.abs(np.degrees(yaw_fixed)) > 45.0 + 7.5)
    residual = np.array([o.residual_deg for o in servable if o.served])
    residual_fixed = np.array([o.residual_deg for o in fixed if o.served])

    print(f"intent_lead_s_p05: {np.percentile(leads(full), 5):.3f}")
    print(f"intent_lead_s_p50: {np.percentile(leads(full), 50):.3f}")
    print(f"intent_accuracy_pct: {accuracy(full):.1f}")
    print(f"target_lead_s_p05: {np.percentile(target_leads(full), 5):.3f}")
    print(f"target_accuracy_pct: {target_accuracy(full):.1f}")
    print(f"palm_only_intent_lead_s_p05: {np.percentile(leads(palm), 5):.3f}")
    print(f"palm_only_intent_lead_s_p50: {np.percentile(leads(palm), 50):.3f}")
    print(f"palm_only_intent_accuracy_pct: {accuracy(palm):.1f}")
    print(f"palm_only_target_lead_s_p05: {np.percentile(target_leads(palm), 5):.3f}")
    print(f"redirection_deg_p95: {np.percentile(need_15, 95):.2f}")
    print(f"redirection_deg_p95_2p5deg_map: {np.percentile(need_2p5, 95):.2f}")
    print(f"redirection_injected_deg_p95: {np.percentile(injected, 95):.2f}")
    print(f"redirection_injected_deg_max: {injected.max():.2f}")
    print(f"walls_beyond_the_yaw_range_pct: {outside:.1f}")
    print(f"redirection_residual_deg_p95: {np.percentile(residual, 95):.2f}" if len(residual) else
          "redirection_residual_deg_p95: nan")
    print(f"no_redirection_residual_deg_p95: {np.percentile(residual_fixed, 95):.2f}" if len(residual_fixed) else
          "no_redirection_residual_deg_p95: nan")
    print(f"rotation_gain_violations: {sum(o.gain_violations for o in full)}")
    doors = [o for o in full if o.episode.kind == IntentKind.DOOR]
    print(f"targets_refused: {sum(o.refused_targets for o in full)}")
    print(f"door_targets_refused: {sum(o.refused_targets for o in doors)}")
    print(f"door_episodes_refused: {sum(o.refused_targets > 0 for o in doors)}  (of door_episodes {len(doors)})")
    print(f"touches_servable_pct: {pct([o.servable for o in contacts]):.1f}")
    print(f"touches_served_pct: {pct([o.served for o in servable]):.1f}")
    print(f"no_redirection_touches_served_pct: {pct([o.served for o in fixed if not math.isnan(o.contact_t_s)]):.1f}")
    print(f"unservable_announced_pct: {pct([o.announced_unservable for o in unservable]):.1f}")
    unserved = [o for o in contacts if not o.served]
    print(f"unserved_touches: {len(unserved)}")
    print(f"unserved_announced: {sum(o.announced_unservable for o in unserved)}")
    print(f"touches_without_contact: {len(full) - len(contacts)}")
    if os.path.isfile(args.demo_log):
        import json

        with open(args.demo_log, encoding="utf-8") as f:
            walk = json.load(f)["touches"]
        expected = [t for t in walk if not t["announced"]]
        print(f"gym_walk_touches_served_pct: {pct([t['served'] for t in expected]):.1f}  "
              f"(of {len(expected)} not announced unservable; all {len(walk)}: {pct([t['served'] for t in walk]):.1f}; "
              f"{args.demo_log})")
    else:
        print(f"gym_walk_touches_served_pct: skipped (no {args.demo_log}: run make demo first)")
    print(f"episodes: {len(full)}")
    print(f"seconds: {time.perf_counter() - t0:.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
