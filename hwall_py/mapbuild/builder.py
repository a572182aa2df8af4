"""`build_map`: a per-plane reachability map from a URDF, in parallel, written atomically.

    settings = BuildSettings(urdf_path="description/hwall_rig.urdf")
    contents, report = build_map(settings)             # MapContents, BuildReport
    build_map(settings, output_path="maps/x.hwmap")    # also writes it (write_map: atomic)

Order of work: check the input (URDF frames and joints, grids, yaw list, that each
orientation is possible at all) before any solve, so bad input fails fast and writes
nothing; then the orientations (orientation.OrientationBuilder), in chains of up to four
neighbouring yaw samples each seeded from the one before (orientation_chains), the chains
spread over worker processes (jobs; default os.cpu_count()); then the header and write_map.
Each orientation's random numbers come from (seed, yaw) and the chains from the number of
samples alone, so a map does not depend on the number of processes. A failure or Ctrl-C
stops the workers and leaves the target file as it was (write_map is only called with a
complete map).
"""

from __future__ import annotations

import ctypes
import dataclasses
import datetime
import math
import multiprocessing
import os
import signal
import time
from typing import Callable

import numpy as np

from hwall_py.description.collision import CollisionSettings, CollisionSettingsError, RigCollisionModel
from hwall_py.maps.mapfile import Grid1D, MapContents, RobotIdentity, merge_intervals, write_map
from hwall_py.mapbuild import grid as grids
from hwall_py.mapbuild.collision_filter import filter_orientation
from hwall_py.mapbuild.kinematics import ArmModel, ModelError
from hwall_py.mapbuild.orientation import AlgorithmParams, OrientationBuilder
from hwall_py.mapbuild.problem import IPOPT_OPTIONS, LineSolver
from hwall_py.mapbuild.projection import LineSpec, project

BUILDER_NAME = "hwall_py.mapbuild"
BUILDER_VERSION = 1


class BuildError(ValueError):
    """Bad input to a map build (the message names the problem and the fix); nothing written."""


@dataclasses.dataclass(frozen=True)
class BuildSettings:
    urdf_path: str
    base_frame: str = "iiwa_link_0"
    panel_frame: str = "panel"
    yaw_samples_deg: tuple[float, ...] = grids.PAPER_YAW_DEG
    d_grid: Grid1D | None = None  # None: the default, from the model (grid.default_grids)
    z_grid: Grid1D | None = None
    spacing_m: float = grids.PAPER_SPACING_M  # for the default grids only
    roll_free: bool = False
    joint_margin_rad: float = 0.0
    behind_wall_margin_m: float | None = None  # None: off
    seed: int = 0
    jobs: int | None = None  # None: os.cpu_count()
    lookup_margin_m: float | None = None  # None: recommended from the build (see recommend_lookup_margin)
    robot_name: str | None = None  # None: the URDF's <robot name>
    tool_name: str | None = None  # None: from the links beyond the last joint
    reproducible: bool = False  # True: no timing or date in the header (same inputs -> same bytes)
    # Collision-free maps (docs/map_builder.md): None builds the joint-limit-only map of before.
    collision: CollisionSettings | None = CollisionSettings()
    collision_step_m: float = 0.02  # sample spacing along each interval
    collision_random_starts: int = 4  # per sample the cheap seeds leave blocked
    params: AlgorithmParams = AlgorithmParams()


@dataclasses.dataclass
class BuildReport:
    seconds: float
    orientation_stats: list[dict]
    lookup_margin_m: float

    @property
    def ipopt_solves(self) -> int:
        return sum(s["ipopt_solves"] for s in self.orientation_stats)


ProgressCallback = Callable[[float, str], None]


# ---- input checks -----------------------------------------------------------------------------


def _load_arm(settings: BuildSettings) -> ArmModel:
    try:
        return ArmModel.from_urdf(settings.urdf_path, settings.base_frame, settings.panel_frame)
    except ModelError as error:
        raise BuildError(str(error)) from None


def _resolve(settings: BuildSettings, arm: ArmModel) -> tuple[np.ndarray, Grid1D, Grid1D, LineSpec]:
    try:
        grids.check_yaw_samples_deg(list(settings.yaw_samples_deg))
        yaw_rad = np.radians(np.asarray(settings.yaw_samples_deg, dtype=float))
        if settings.d_grid is None or settings.z_grid is None:
            d_default, z_default = grids.default_grids(arm, yaw_rad, settings.spacing_m)
        d_grid = settings.d_grid or d_default
        z_grid = settings.z_grid or z_default
        grids.check_grid(d_grid, "d grid (plane distances)")
        grids.check_grid(z_grid, "z grid (heights)")
    except grids.GridError as error:
        raise BuildError(str(error)) from None
    margin = float(settings.joint_margin_rad)
    if not (math.isfinite(margin) and margin >= 0):
        raise BuildError(f"joint limit margin {margin!r} rad must be a finite number >= 0")
    wall = settings.behind_wall_margin_m
    if wall is not None and not (math.isfinite(wall) and wall >= 0):
        raise BuildError(f"behind-the-wall margin {wall!r} m must be a finite number >= 0")
    if settings.lookup_margin_m is not None and not (math.isfinite(settings.lookup_margin_m) and settings.lookup_margin_m >= 0):
        raise BuildError(f"lookup margin {settings.lookup_margin_m!r} m must be a finite number >= 0")
    if settings.collision is not None:
        try:
            settings.collision.validate()
            settings.collision.keep_out()
        except CollisionSettingsError as error:
            raise BuildError(str(error)) from None
        if not (math.isfinite(settings.collision_step_m) and settings.collision_step_m > 0):
            raise BuildError(f"collision sample step {settings.collision_step_m!r} m must be a finite number > 0")
    if settings.jobs is not None and settings.jobs < 1:
        raise BuildError(f"jobs = {settings.jobs} must be at least 1")
    try:
        lo, hi = arm.limits(margin)
    except ModelError as error:
        raise BuildError(str(error)) from None
    spec = LineSpec(arm, lo, hi, bool(settings.roll_free), None if wall is None else float(wall))
    return yaw_rad, d_grid, z_grid, spec


def _check_orientations(spec: LineSpec, yaw_rad: np.ndarray, seed: int) -> None:
    """Refuses a yaw sample whose board orientation no configuration within the limits
    gives (whatever the position): many random starts projected onto the orientation alone,
    Such an orientation would give an all-empty map. (Random starts can miss an orientation
    that only a sliver of the joint space gives; 512 of them find every yaw of the iiwa.)"""
    rng = np.random.default_rng([seed, 7])
    starts = 512
    for yaw in yaw_rad:
        Q = rng.uniform(spec.lower_rad, spec.upper_rad, (starts, spec.arm.dof))
        _, _, ok = project(spec, Q, float(yaw), np.zeros(starts), np.zeros(starts), iterations=20, orientation_only=True)
        if np.any(ok):
            continue
        roll = "its roll free" if spec.roll_free else "its roll fixed (panel x horizontal)"
        raise BuildError(
            f"the arm can never hold the board at yaw {math.degrees(float(yaw)):g} deg with {roll}: no "
            f"configuration within the joint limits (minus the margin) gives that orientation (tried {starts} "
            f"starts); drop that yaw sample, widen the joint limits or reduce --joint-margin-deg"
        )


# ---- workers ------------------------------------------------------------------------------------

_WORKER: dict = {}


def _single_threaded_blas() -> None:
    """One BLAS thread per process: the builder's parallelism is its processes, and OpenBLAS
    threads spinning beside them only slow the small products down."""
    for name in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ[name] = "1"
    try:
        with open("/proc/self/maps") as maps:
            paths = {line.split()[-1] for line in maps if "openblas" in line.lower() and line.strip().endswith(".so")}
    except OSError:
        return
    for path in sorted(paths):
        try:
            lib = ctypes.CDLL(path)
        except OSError:
            continue
        for symbol in ("scipy_openblas_set_num_threads64_", "scipy_openblas_set_num_threads", "openblas_set_num_threads"):
            fn = getattr(lib, symbol, None)
            if fn is not None:
                try:
                    fn(ctypes.c_int(1))
                except Exception:  # noqa: BLE001 - best effort only
                    pass
                break


# glibc's malloc: the builder's numpy temporaries (a few hundred kB to a few MB each, made and
# freed thousands of times a second) are above its mmap threshold, so each one was a fresh
# mmap whose pages the kernel zeroes on first touch and unmaps on free: about a fifth of the
# build's CPU went to page faults (system time). Served from the heap and kept there, they
# cost nothing of the sort. Only allocation changes, never arithmetic: the map is the same.
_M_TRIM_THRESHOLD, _M_TOP_PAD, _M_MMAP_THRESHOLD = -1, -2, -3
_MALLOC_SETTINGS = ((_M_MMAP_THRESHOLD, 32 << 20), (_M_TRIM_THRESHOLD, 128 << 20), (_M_TOP_PAD, 16 << 20))


def _heap_for_temporaries() -> bool:
    """Sets glibc malloc's mmap threshold to 32 MB, its trim threshold to 128 MB and its top pad
    to 16 MB in this process (and the workers it forks). Best effort: False where the C
    library is not glibc (nothing changes there)."""
    try:
        libc = ctypes.CDLL(None)
        mallopt = libc.mallopt
    except (OSError, AttributeError):
        return False
    mallopt.argtypes, mallopt.restype = (ctypes.c_int, ctypes.c_int), ctypes.c_int
    return all(mallopt(param, value) == 1 for param, value in _MALLOC_SETTINGS)


def _worker_init(settings: BuildSettings, queue) -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the parent's to handle
    _single_threaded_blas()
    # The context the parent built before forking (_run_in_pool) is kept: the workers share it
    # instead of each importing adam and building the NLP and the collision model again.
    context = {key: _WORKER[key] for key in ("context", "context_key") if key in _WORKER}
    _WORKER.clear()
    _WORKER.update(context)
    _WORKER["queue"] = queue


def _worker_context(settings: BuildSettings):
    """(spec, solver, ring, ball, yaw_rad, d_grid, z_grid) for this process, built once."""
    key = repr(settings)
    if _WORKER.get("context_key") != key:
        arm = _load_arm(settings)
        yaw_rad, d_grid, z_grid, spec = _resolve(settings, arm)
        solver = LineSolver(spec)
        ring = arm.ring_bound(float(settings.joint_margin_rad))
        collision = None if settings.collision is None else RigCollisionModel(settings.urdf_path, settings.collision,
                                                                              settings.base_frame)
        _WORKER["context"] = (spec, solver, ring, arm.reach_bound_m(), yaw_rad, d_grid, z_grid, collision)
        _WORKER["context_key"] = key
    return _WORKER["context"]


def _orientation_seed(seed: int, yaw_rad: float) -> np.random.SeedSequence:
    # From the seed and the yaw itself (micro-degrees), not its index in the list.
    return np.random.SeedSequence([int(seed) & 0xFFFFFFFF, int(round(math.degrees(yaw_rad) * 1e6)) & 0xFFFFFFFF])


CHAIN_LENGTH = 4


def orientation_chains(count: int, chain_length: int = CHAIN_LENGTH) -> list[list[int]]:
    """Yaw samples (indices, in order) split into contiguous chains of at most chain_length:
    within a chain each orientation is seeded from the one before it (turned by the base
    joint), so the chains, not the orientations, are the parallel tasks. The split depends
    only on the number of samples, so the map does not depend on the number of processes."""
    chains = max(1, math.ceil(count / chain_length))
    bounds = np.linspace(0, count, chains + 1).round().astype(int)
    return [list(range(bounds[c], bounds[c + 1])) for c in range(chains) if bounds[c + 1] > bounds[c]]


def _build_chain(settings: BuildSettings, chain: list[int], progress: Callable[[int, str, float], None] | None = None):
    spec, solver, ring, ball, yaw_rad, d_grid, z_grid, collision = _worker_context(settings)
    turn = spec.arm.base_turn_sign()
    results = []
    previous = None
    for index in chain:
        yaw = float(yaw_rad[index])
        rng = np.random.default_rng(_orientation_seed(settings.seed, yaw))

        def report(stage: str, fraction: float, index=index) -> None:
            if progress is not None:
                progress(index, stage, fraction)

        builder = OrientationBuilder(spec, solver, ring, ball, yaw, d_grid.nodes(), z_grid.nodes(), settings.params, rng,
                                     report, previous=previous, base_turn_sign=turn)
        intervals = builder.run()
        stats = builder.stats.as_dict()
        if collision is not None:
            report("collisions", 0.0)
            crng = np.random.default_rng([*_orientation_seed(settings.seed, yaw).entropy, 12])
            intervals, cstats = filter_orientation(builder, intervals, collision, crng, settings.collision_step_m,
                                                   settings.collision_random_starts)
            stats["collision"] = cstats.as_dict()
        results.append((index, intervals, stats))
        report("done", 1.0)
        previous = builder
    return results


def _worker_task(settings: BuildSettings, chain: list[int]):
    queue = _WORKER.get("queue")

    def progress(i: int, stage: str, fraction: float) -> None:
        if queue is not None:
            queue.put((i, stage, fraction))

    return _build_chain(settings, chain, progress)


# ---- progress bar ---------------------------------------------------------------------------------

_STAGE_WEIGHT = {"seeds": 0.3, "ends": 0.4, "consensus": 0.2}  # "done" is 1


class _ProgressBar:
    """Plain-text progress on stderr: one line rewritten with \\r (a newline at the end)."""

    def __init__(self, count: int, stream=None, label: str = "map build"):
        self.count = count
        self.fraction = [0.0] * count
        self.stream = stream
        self.label = label
        self.start = time.perf_counter()
        self._last = 0.0
        # Not a terminal (a log file): one line per finished orientation instead of \r updates.
        self._tty = bool(stream is not None and getattr(stream, "isatty", lambda: False)())
        self._done_printed = 0

    def update(self, index: int, stage: str, fraction: float) -> None:
        if stage == "done":
            value = 1.0
        elif stage == "ends":
            value = _STAGE_WEIGHT["seeds"] + _STAGE_WEIGHT["ends"] * fraction
        elif stage == "consensus":
            value = _STAGE_WEIGHT["seeds"] + _STAGE_WEIGHT["ends"] + _STAGE_WEIGHT["consensus"]
        else:
            value = _STAGE_WEIGHT["seeds"] * fraction
        self.fraction[index] = max(self.fraction[index], value)
        self.render()

    def render(self, force: bool = False) -> None:
        if self.stream is None:
            return
        now = time.perf_counter()
        if not self._tty:
            done = sum(1 for f in self.fraction if f >= 1.0)
            if done > self._done_printed:
                self._done_printed = done
                self.stream.write(f"{self.label}: {done}/{self.count} orientations done, {now - self.start:.1f} s\n")
                self.stream.flush()
            return
        if not force and now - self._last < 0.2:
            return
        self._last = now
        total = sum(self.fraction) / max(self.count, 1)
        done = sum(1 for f in self.fraction if f >= 1.0)
        width = 30
        filled = int(round(total * width))
        bar = "#" * filled + "." * (width - filled)
        self.stream.write(f"\r{self.label}: [{bar}] {100 * total:5.1f}%  {done}/{self.count} orientations  "
                          f"{now - self.start:6.1f} s")
        self.stream.flush()

    def close(self) -> None:
        if self.stream is not None:
            self.render(force=True)
            if self._tty:
                self.stream.write("\n")
                self.stream.flush()


# ---- the build ------------------------------------------------------------------------------------


def _run_in_process(settings: BuildSettings, chains: list[list[int]], bar: _ProgressBar, on_progress):
    def progress(i: int, stage: str, fraction: float) -> None:
        bar.update(i, stage, fraction)
        if on_progress is not None:
            on_progress(i, stage, fraction)

    results = []
    for chain in chains:
        results += _build_chain(settings, chain, progress)
    return results


def _run_in_pool(settings: BuildSettings, chains: list[list[int]], jobs: int, bar: _ProgressBar, on_progress):
    import queue as queue_module

    # Built once here, before the fork, and inherited by every worker (copy-on-write): the set-up
    # (adam's import, the expanded NLP, the collision model: seconds of CPU) is paid once, not
    # once per worker. Nothing in it has run a solve or started a thread yet.
    _worker_context(settings)
    context = multiprocessing.get_context("fork")
    queue = context.Queue()
    pool = context.Pool(jobs, initializer=_worker_init, initargs=(settings, queue))

    def drain() -> None:
        while True:
            try:
                i, stage, fraction = queue.get_nowait()
            except queue_module.Empty:
                return
            bar.update(i, stage, fraction)
            if on_progress is not None:
                on_progress(i, stage, fraction)

    try:
        # Longest chains first: the pool then ends with the short ones.
        order = sorted(range(len(chains)), key=lambda c: (-len(chains[c]), c))
        pending = {c: pool.apply_async(_worker_task, (settings, chains[c])) for c in order}
        results = []
        while pending:
            drain()
            for c in [c for c, r in pending.items() if r.ready()]:
                results += pending.pop(c).get()
            time.sleep(0.02)
        pool.close()
        pool.join()
        drain()
        return sorted(results, key=lambda r: r[0])
    except BaseException:
        pool.terminate()
        pool.join()
        raise
    finally:
        queue.close()
        queue.join_thread()


MIN_LOOKUP_MARGIN_M = 0.002


def recommend_lookup_margin(contents: MapContents) -> float:
    """The s-margin recommended for conservative lookups (header margins.lookup_margin_m).

    A lookup between nodes trusts s only inside all four corner nodes' intervals (each shrunk
    by the margin). That is safe wherever an interval end is concave across the cell; where
    it bends into the set between nodes the true end can lie inside the corners' common part
    by up to the sag of a parabola through three nodes, max(0, second difference) / 8. The
    recommendation is the 99th percentile of that sag over every interval end with a full
    three-node stencil along d and along z, but at least MIN_LOOKUP_MARGIN_M = 2 mm: the size
    of the model's own uncertainty (the two published iiwa 7 descriptions differ by about
    1 mm at the wrist) with room for the builder's tolerances (solver 1e-9, ring ends
    1e-4 m inside the ring: both conservative). Rounded up to 0.5 mm. Measured on the default
    grid, the corners' common part held no unreachable point at any cell centre (docs)."""
    nd, nz = contents.d_grid.count, contents.z_grid.count
    node_begin = np.asarray(contents.node_begin, dtype=np.int64)
    intervals = np.asarray(contents.intervals_m, dtype=float).reshape(-1, 2)
    counts = np.diff(node_begin)
    sags = []
    for i in range(contents.orientation_count):
        nodes = np.arange(i * nd * nz, (i + 1) * nd * nz)
        has = counts[nodes] > 0
        lo = np.full(nd * nz, np.nan)
        hi = np.full(nd * nz, np.nan)
        lo[has] = intervals[node_begin[nodes[has]], 0]
        hi[has] = intervals[node_begin[nodes[has] + 1] - 1, 1]
        for values, inward_sign in ((lo.reshape(nd, nz), -1.0), (hi.reshape(nd, nz), 1.0)):
            # Lowest s, f: the set is s >= f and the lookup trusts s >= max of the corners;
            # f can rise above both between nodes only where f'' < 0. Highest s: where f'' > 0.
            for axis in (0, 1):
                f = np.moveaxis(values, axis, 0)
                second = f[:-2] - 2.0 * f[1:-1] + f[2:]
                ok = np.isfinite(second)
                sags.extend(np.abs(second[ok]) / 8.0 * (np.sign(second[ok] * inward_sign) > 0))
    p99 = float(np.percentile(np.asarray(sags), 99.0)) if sags else 0.0
    return max(MIN_LOOKUP_MARGIN_M, math.ceil(p99 / 0.0005 - 1e-9) * 0.0005)


def _tool_name(arm: ArmModel) -> str:
    """The links beyond the arm that have collision geometry, boxes with their size in mm,
    e.g. "tool_link+board_link_400x300x5mm"; the panel frame's name if there are none."""
    parts = []
    for name in arm.frame_names[len(arm.arm_links):]:
        shapes = arm.link_shapes.get(name, [])
        if not shapes:
            continue
        part = name
        boxes = [shape for shape in shapes if shape["shape"] == "box"]
        if boxes:
            size = [float(v) * 1000.0 for v in boxes[0]["size_m"]]
            part += "_" + "x".join(f"{v:g}" for v in size) + "mm"
        parts.append(part)
    return "+".join(parts) if parts else arm.panel_frame


def build_map(
    settings: BuildSettings,
    output_path: str | os.PathLike | None = None,
    progress_stream=None,
    on_progress: Callable[[int, str, float], None] | None = None,
) -> tuple[MapContents, BuildReport]:
    """Builds the map of `settings`; writes it atomically to output_path if given. Raises
    BuildError for bad input (before any solve; nothing written). progress_stream: a text
    stream for the progress bar (e.g. sys.stderr), None for quiet; on_progress(index, stage,
    fraction) is called in this process as orientations advance (tests use it)."""
    t_start = time.perf_counter()
    _heap_for_temporaries()
    if output_path is not None:
        directory = os.path.dirname(os.path.abspath(os.fspath(output_path)))
        if not os.path.isdir(directory):
            raise BuildError(f"cannot write '{os.fspath(output_path)}': directory '{directory}' does not exist")
        if not os.access(directory, os.W_OK):
            raise BuildError(f"cannot write '{os.fspath(output_path)}': directory '{directory}' is not writable")
    arm = _load_arm(settings)
    yaw_rad, d_grid, z_grid, spec = _resolve(settings, arm)
    _check_orientations(spec, yaw_rad, settings.seed)
    count = len(yaw_rad)
    chains = orientation_chains(count)
    jobs = min(settings.jobs or os.cpu_count() or 1, len(chains))
    bar = _ProgressBar(count, progress_stream)
    try:
        if jobs <= 1:
            results = _run_in_process(settings, chains, bar, on_progress)
        else:
            results = _run_in_pool(settings, chains, jobs, bar, on_progress)
    finally:
        bar.close()
    nd, nz = d_grid.count, z_grid.count
    per_node = []
    for _, intervals, _ in results:
        for node in range(nd * nz):
            per_node.append(merge_intervals(intervals[node]) if intervals[node].shape[0] else np.zeros((0, 2)))
    seconds = time.perf_counter() - t_start
    stats = [s for _, _, s in results]
    robot = RobotIdentity(
        robot_name=settings.robot_name or arm.robot_name,
        tool_name=settings.tool_name or _tool_name(arm),
        urdf_sha256=arm.urdf_sha256,
        base_frame=settings.base_frame,
        panel_frame=settings.panel_frame,
    )
    contents = MapContents.empty(robot, yaw_rad, d_grid, z_grid, roll_free=settings.roll_free,
                                 joint_limit_margin_rad=float(settings.joint_margin_rad))
    contents.set_all_intervals(per_node)
    lookup_margin = settings.lookup_margin_m if settings.lookup_margin_m is not None else recommend_lookup_margin(contents)
    contents.lookup_margin_m = float(lookup_margin)
    contents.build_settings_json = _canonical_build(settings, arm, stats, seconds, jobs, lookup_margin)
    if output_path is not None:
        write_map(output_path, contents)
    return contents, BuildReport(seconds, stats, float(lookup_margin))


def _canonical_build(settings, arm, stats, seconds, jobs, lookup_margin) -> str:
    import casadi

    from hwall_py.maps.mapfile import canonical_json

    build = {
        "builder": BUILDER_NAME,
        "builder_version": BUILDER_VERSION,
        "solver": {"name": "ipopt", "via": f"casadi {casadi.__version__}", "kinematics": "adam-robotics (casadi SX, expanded)",
                   "options": {k: v for k, v in IPOPT_OPTIONS.items()}},
        "seed": int(settings.seed),
        "urdf": os.path.basename(settings.urdf_path),
        "joints": list(arm.joint_names),
        "roll": "free" if settings.roll_free else "fixed",
        "joint_margin_rad": float(settings.joint_margin_rad),
        "behind_wall_margin_m": None if settings.behind_wall_margin_m is None else float(settings.behind_wall_margin_m),
        "yaw_samples_deg": [float(v) for v in settings.yaw_samples_deg],
        "algorithm": settings.params.as_dict(),
        "lookup_margin_rule": "recommended from the map (p99 of the between-node sag)" if settings.lookup_margin_m is None else "given",
        "collision": None if settings.collision is None else {
            **settings.collision.identity(),
            "sample_step_m": float(settings.collision_step_m),
            "random_starts": int(settings.collision_random_starts),
            "counts": {key: (round(sum(s["collision"][key] for s in stats), 6) if isinstance(stats[0]["collision"][key], float)
                             else int(sum(s["collision"][key] for s in stats)))
                       for key in stats[0]["collision"] if key != "seconds"},
        },
        "counts": {
            "lines": sum(s["lines"] for s in stats),
            "lines_inside_ring": sum(s["ring_lines"] for s in stats),
            "lines_reachable": sum(s["feasible_lines"] for s in stats),
            "ends": sum(s["ends"] for s in stats),
            "ends_at_ring": sum(s["ends_certified_by_ring"] for s in stats),
            "ipopt_solves": sum(s["ipopt_solves"] for s in stats),
            "ipopt_iterations": sum(s["ipopt_iterations"] for s in stats),
            "ipopt_failures": sum(s["ipopt_failures"] for s in stats),
            "consensus_improvements": sum(s["consensus_improvements"] for s in stats),
            "gaps_split": sum(s["gaps"] for s in stats),
        },
    }
    if not settings.reproducible:
        build["timing"] = {
            "seconds": round(seconds, 3),
            "jobs": int(jobs),
            "per_orientation_seconds": [round(sum(s["seconds"].values()) + s.get("collision", {}).get("seconds", 0.0), 3)
                                        for s in stats],
            "collision_seconds": round(sum(s.get("collision", {}).get("seconds", 0.0) for s in stats), 3),
        }
        build["created_utc"] = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")
    return canonical_json(build)
