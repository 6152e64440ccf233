"""Every IK solution of the general 6R: dhkin beside ik-geo's search and rtb's Raghavan–Roth.

For the Kinova Jaco (60° wrist, no closed form) and for random 6R arms (a, d uniform in
(−1, 1) m, α and offsets uniform angles), poses come from random joint values. Prints:

- per-pose time for one pose per call (median), and per pose in one batch call (dhkin);
- mean solutions per pose with pose error below 1e-6 (and below 1e-3, for the search's
  approximate roots), poses whose generating q was missed, largest pose error;

for dhkin (``dhkin.ik.general6r``), ik-geo's general 6-DOF 2D search
(``ik_geo.Robot.gen_six_dof``), roboticstoolbox-python 1.5's ``analytic_ik``
(Raghavan–Roth, derived symbolically once per arm) and, with ``--ssik``, ssik's
general 6R (``ssik.Manipulator.from_dh``, Raghavan–Roth; its per-arm preparation, a
symbolic derivation, is timed apart), each where installed. dhkin's time for the
first pose of a new arm (its set-up included) follows the table. Then a no-miss run:
``--poses`` random poses (default 10,000) over random arms, batched.

Every time is printed beside its ratio to EAIK's C++ call for the PUMA 560
(``eaik.IK_HP.HPRobot.IK``, one pose per call, as in ``benchmarks/ik.py``) measured in
the same run, before and after the table (the smaller of the two), so that figures
from different machines, or from one shared machine at different loads, compare.

Run with the reference libraries installed (``pip install ".[compare]"``; ik-geo and
roboticstoolbox-python 1.5 with SymPy), or dhkin alone:
    python benchmarks/ik_general6r.py [--poses 10000] [--single 100] [--arms 2] [--ssik]
                                      [--no-rtb]

``--batch-only`` prints dhkin's four timings alone, in CPU time (``time.process_time``,
which the other processes of a shared machine do not inflate), beside EAIK's PUMA call
timed the same way in the same process: one pose per call, batches of 200 and 500 and
the first pose of a new arm, for ``--arms`` random 6R arms (seconds, not minutes):
    python benchmarks/ik_general6r.py --batch-only [--arms 3] [--single 50]
"""

from __future__ import annotations

import argparse
import gc
import os
import time
import warnings
from collections.abc import Callable
from typing import Any

import numpy as np

import dhkin
from dhkin.ik import general6r
from ik import best_time, eaik_robot
from ik import poses as random_poses
from ik import unlimited as without_limits

FOUND_TOL = 1e-6
"""Joint distance [rad] at which the generating q counts as found."""
POSE_TOL = 1e-6
"""Pose error [m + rad] below which a reference library's solution counts."""


def random_arm(rng: np.random.Generator) -> dhkin.Robot:
    rows = np.column_stack([rng.uniform(-1, 1, 6), rng.uniform(-np.pi, np.pi, 6),
                            rng.uniform(-1, 1, 6), rng.uniform(-np.pi, np.pi, 6)])
    return dhkin.Robot.from_table(rows, name="random 6R")


def unlimited(robot: dhkin.Robot) -> dhkin.Robot:
    joints = tuple(type(j)(**{**{f: getattr(j, f) for f in j.__slots__}, "qlim": None})
                   for j in robot.joints)
    return robot.replace(joints=joints)


def pose_error(robot: dhkin.Robot, q: np.ndarray, T: np.ndarray) -> np.ndarray:
    """Position error [m] plus rotation angle [rad] (atan2 form: exact near zero)."""
    pose = robot.fk(q)
    R = np.swapaxes(pose[..., :3, :3], -1, -2) @ T[..., :3, :3]
    cosine = (np.trace(R, axis1=-2, axis2=-1) - 1) / 2
    sine = np.linalg.norm(R - np.swapaxes(R, -1, -2), axis=(-2, -1)) / (2 * np.sqrt(2))
    return np.linalg.norm(pose[..., :3, 3] - T[..., :3, 3], axis=-1) + np.arctan2(sine, cosine)


def gap(q: np.ndarray, q_ref: np.ndarray) -> float:
    if len(q) == 0:
        return np.inf
    return float(np.min(np.max(np.abs(np.angle(np.exp(1j * (q - q_ref)))), axis=-1)))


def timed(function: Callable[[], Any], repeat: int = 1) -> tuple[Any, float]:
    """Result and best wall time [s] of ``repeat`` calls."""
    best = np.inf
    for _ in range(repeat):
        start = time.perf_counter()
        out = function()
        best = min(best, time.perf_counter() - start)
    return out, best


def eaik_puma_calls(count: int) -> Callable[[], object] | None:
    """EAIK's C++ call for the PUMA 560 on ``count`` random poses, one pose per call, as a
    thunk to time, or None where EAIK is not installed."""
    robot = without_limits(dhkin.models.puma560())
    try:
        solver, M = eaik_robot(robot)
    except ImportError:
        return None
    _, T = random_poses(robot, count)
    T[:, :3, :3] = T[:, :3, :3] @ M[:3, :3].T  # EAIK's tool frame, as benchmarks/ik.py
    return lambda: [solver.IK(T[k]) for k in range(count)]


def yardstick(count: int = 500) -> float:
    """EAIK's C++ call for the PUMA 560, one pose per call [s] (best of five runs), or NaN
    where EAIK is not installed."""
    calls = eaik_puma_calls(count)
    if calls is None:
        return float("nan")
    _, seconds = timed(calls, repeat=5)
    return seconds / count


def ratio(seconds: float, reference: float) -> str:
    """``seconds`` as a multiple of the yardstick, or "-" without one."""
    return "-" if not np.isfinite(reference) else f"{seconds / reference:,.0f}x"


# ---------------------------------------------------------------------- solvers


def dhkin_single(robot: dhkin.Robot, T: np.ndarray) -> np.ndarray:
    return np.asarray(general6r.solve(robot, T, limits=False).q)


def ikgeo_solver(robot: dhkin.Robot) -> Callable[[np.ndarray], np.ndarray] | None:
    """ik-geo's general 6-DOF solver for a standard-DH robot (axes h, offsets p at q = 0)."""
    try:
        import ik_geo
    except ImportError:
        return None
    frames = robot.fk_all(np.zeros(6))  # frames 0..6 in the world (base applied)
    h = frames[:-1, :3, 2]
    origins = frames[:, :3, 3]
    p = np.vstack([origins[:1], np.diff(origins, axis=0)])  # p01 .. p6T, T at frame 6
    solver = ik_geo.Robot.gen_six_dof(h.tolist(), p.tolist())
    R_zero = frames[-1, :3, :3]

    def solve(T: np.ndarray) -> np.ndarray:
        # ik-geo reads R transposed (checked against its forward_kinematics)
        pose = T @ np.linalg.inv(robot.tool)
        out = solver.get_ik((pose[:3, :3] @ R_zero.T).T, pose[:3, 3])
        return np.array([s[0] for s in out], dtype=float).reshape(-1, 6)
    return solve


def ssik_solver(robot: dhkin.Robot) -> tuple[Callable[[np.ndarray], np.ndarray], float] | None:
    """ssik's solver for a revolute standard-DH robot (``Manipulator.from_dh``; its joint
    variable is θ, so dhkin's offsets are subtracted, and base and tool are taken off the
    target) and the time of its per-arm preparation [s]; None where ssik is missing or
    refuses the arm."""
    try:
        import ssik
    except ImportError:
        return None
    if robot.kinds != "RRRRRR" or robot.convention.value != "standard":
        return None
    table = np.asarray(robot.table, dtype=float)
    offsets = table[:, 3]
    try:
        arm = ssik.Manipulator.from_dh(table[:, 1], table[:, 0], table[:, 2])
        start = time.perf_counter()
        arm.prepare()  # the symbolic derivation, once per arm
        prepared = time.perf_counter() - start
    except Exception as error:  # report any refusal
        print(f"  ssik unavailable for {robot.name}: {error}")
        return None
    base_inverse, tool_inverse = np.linalg.inv(robot.base), np.linalg.inv(robot.tool)

    def solve(T: np.ndarray) -> np.ndarray:
        found = arm.solve(base_inverse @ T @ tool_inverse, respect_limits=False)
        return np.array([s.q for s in found], dtype=float).reshape(-1, 6) - offsets
    return solve, prepared


def rtb_solver(robot: dhkin.Robot) -> Callable[[np.ndarray], np.ndarray] | None:
    """roboticstoolbox-python 1.5's analytic_ik (Raghavan–Roth) for a standard-DH robot."""
    try:
        import roboticstoolbox as rtb
    except ImportError:
        return None
    links = [rtb.RevoluteDH(a=j.a, alpha=j.alpha, d=j.d, offset=j.offset) for j in robot.joints]
    arm = rtb.DHRobot(links, base=robot.base, tool=robot.tool)
    try:
        ik = arm.analytic_ik()
    except Exception as error:  # report any refusal
        print(f"  rtb analytic_ik unavailable for {robot.name}: {error}")
        return None

    def solve(T: np.ndarray) -> np.ndarray:
        return np.asarray(ik.solve(T, joint_limits=False).q, dtype=float).reshape(-1, 6)
    return solve


# ---------------------------------------------------------------------- benchmark


def compare(robot: dhkin.Robot, poses: int, rng: np.random.Generator,
            with_ssik: bool = False, with_rtb: bool = True) -> tuple[list[tuple[Any, ...]], float]:
    """The table's rows for one arm, and dhkin's time for its first pose (set-up included)."""
    q = rng.uniform(-np.pi, np.pi, (poses, 6))
    T = robot.fk(q)
    rows = []
    if os.environ.get("DHKIN_NUMBA") != "0":
        dhkin.compile(["general-6r"])  # steady state: the compiled stages, at every size
    _, first = timed(lambda: general6r.solve(robot, T[0], limits=False))  # plan included
    general6r.solve(robot, T[:2], limits=False)  # warm up: per-robot plan, compiled kernels
    batch, batch_time = timed(lambda: general6r.solve(robot, T, limits=False), repeat=3)
    errors = pose_error(robot, batch.q[batch.valid], np.repeat(T, batch.count, axis=0))
    missed = sum(gap(batch[k].q, q[k]) > FOUND_TOL for k in range(poses))
    solvers: list[tuple[str, Callable[[np.ndarray], np.ndarray] | None]] = [
        ("dhkin general6r", lambda pose: dhkin_single(robot, pose)),
        ("ik-geo gen_six_dof", ikgeo_solver(robot)),
        ("rtb 1.5 analytic_ik", rtb_solver(robot) if with_rtb else None),
    ]
    ssik = ssik_solver(robot) if with_ssik else None
    if ssik is not None:
        solvers.append((f"ssik general_6r (set-up {ssik[1]:.1f} s)", ssik[0]))
    # rtb's symbolic derivation leaves millions of SymPy objects alive; frozen, the
    # garbage collector stops walking them during every library's timings below
    gc.collect()
    gc.freeze()
    for name, solve in solvers:
        if solve is None:
            continue
        solve(T[0])  # warm up
        times, exact, approximate, misses, worst = [], [], [], 0, 0.0
        for k in range(poses):
            found, seconds = timed(lambda k=k, solve=solve: solve(T[k]), repeat=3)
            times.append(seconds)
            errors_k = pose_error(robot, found, np.broadcast_to(T[k], (len(found), 4, 4)))
            good = found[errors_k < POSE_TOL]
            exact.append(len(good))
            approximate.append(int(np.sum(errors_k < 1e-3)))
            misses += gap(good, q[k]) > FOUND_TOL
            if len(good):
                worst = max(worst, float(errors_k[errors_k < POSE_TOL].max()))
        per_batch = batch_time / poses if name.startswith("dhkin") else np.nan
        if name.startswith("dhkin"):
            worst = max(worst, float(errors.max(initial=0.0)))
            misses = max(misses, missed)
        # times [s] stay numbers until main() knows the yardstick
        rows.append((robot.name, name, float(np.median(times)), per_batch,
                     f"{np.mean(exact):.2f}", f"{max(exact)}", f"{np.mean(approximate):.2f}",
                     f"{misses}/{poses}", f"{worst:.1e}"))
    return rows, first


def no_miss(total: int, rng: np.random.Generator) -> tuple[int, int, float, np.ndarray]:
    per_arm = 500
    missed, worst, counts, seconds = 0, 0.0, [], 0.0
    for _ in range(max(total // per_arm, 1)):
        robot = random_arm(rng)
        q = rng.uniform(-np.pi, np.pi, (per_arm, 6))
        T = robot.fk(q)
        result, elapsed = timed(lambda robot=robot, T=T: general6r.solve(robot, T, limits=False))
        seconds += elapsed
        gaps = np.where(result.valid, np.max(np.abs(np.angle(np.exp(
            1j * (result.q - q[:, None, :])))), axis=-1), np.inf).min(axis=1)
        missed += int(np.sum(gaps > FOUND_TOL))
        worst = max(worst, float(pose_error(robot, result.q[result.valid],
                                            np.repeat(T, result.count, axis=0)).max()))
        counts.append(result.count)
    n = max(total // per_arm, 1) * per_arm
    return n, missed, seconds / n, np.bincount(np.concatenate(counts), minlength=17)


def cpu_yardstick(count: int = 300) -> float:
    """EAIK's C++ call for the PUMA 560, one pose per call [CPU s] (best of
    ``benchmarks/ik.py``'s repeats), or NaN where EAIK is not installed."""
    calls = eaik_puma_calls(count)
    if calls is None:
        return float("nan")
    seconds, _ = best_time(calls, count, time.process_time)
    return seconds


def batch_only(arms: int, single: int, rng: np.random.Generator) -> None:
    """``--batch-only``: dhkin's one pose per call, batches of 200 and 500 and first pose
    of a new arm on random 6R arms, in CPU time beside EAIK's PUMA call (same clock, same
    process, measured before and after; the smaller is used)."""
    if os.environ.get("DHKIN_NUMBA") != "0":
        dhkin.compile(["general-6r"])
    before = cpu_yardstick()
    rows = []
    for _ in range(arms):
        robot = random_arm(rng)
        T = robot.fk(rng.uniform(-np.pi, np.pi, (500, 6)))
        start = time.process_time()
        general6r.solve(robot, T[0], limits=False)  # the first pose: set-up included
        first = time.process_time() - start
        general6r.solve(robot, T[:2], limits=False)  # warm up
        one, _ = best_time(lambda robot=robot, T=T: [general6r.solve(robot, T[k], limits=False)
                                                     for k in range(single)], single,
                           time.process_time)
        sizes = [best_time(lambda robot=robot, T=T, n=n: general6r.solve(robot, T[:n],
                                                                          limits=False),
                           n, time.process_time)[0] for n in (200, 500)]
        rows.append((one, *sizes, first))
    eaik = min(before, cpu_yardstick())
    print(f"EAIK's PUMA 560 call (CPU time): {eaik * 1e6:.2f} µs")
    labels = ("one pose per call", "batch of 200, per pose", "batch of 500, per pose",
              "first pose of a new arm")
    for k, label in enumerate(labels):
        cells = ", ".join(f"{row[k] * 1e3:.3f} ms ({row[k] / eaik:,.1f}x)" for row in rows)
        median = float(np.median([row[k] for row in rows]))
        print(f"  {label:<24s} median {median * 1e3:.3f} ms ({median / eaik:,.1f}x)  [{cells}]")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--single", type=int, default=100, help="poses per arm for the table")
    parser.add_argument("--arms", type=int, default=2, help="random arms in the table")
    parser.add_argument("--poses", type=int, default=10_000, help="poses of the no-miss run")
    parser.add_argument("--no-rtb", action="store_true",
                        help="leave out rtb (its symbolic derivation takes minutes per arm)")
    parser.add_argument("--ssik", action="store_true",
                        help="add ssik's general 6R (its per-arm symbolic set-up takes minutes)")
    parser.add_argument("--batch-only", action="store_true",
                        help="dhkin's CPU times alone beside EAIK's (random arms; seconds)")
    args = parser.parse_args()
    warnings.simplefilter("ignore")
    rng = np.random.default_rng(2024)
    if args.batch_only:
        batch_only(args.arms, args.single, rng)
        return
    robots = [unlimited(dhkin.models.jaco())] + [random_arm(rng) for _ in range(args.arms)]
    before = yardstick()
    measured, firsts = [], []
    for robot in robots:
        rows_of_arm, first = compare(robot, args.single, rng, args.ssik, not args.no_rtb)
        measured.extend(rows_of_arm)
        firsts.append(first)
    after = yardstick()
    eaik = min(before, after)
    print(f"yardstick: EAIK's PUMA 560 call, one pose per call: {eaik * 1e6:.2f} µs "
          f"(before the table {before * 1e6:.2f}, after {after * 1e6:.2f}; the smaller is used)\n")

    def cell(seconds: float) -> str:
        return "-" if not np.isfinite(seconds) else f"{seconds * 1e3:.3f} ({ratio(seconds, eaik)})"

    rows = [(*row[:2], cell(row[2]), cell(row[3]), *row[4:]) for row in measured]
    header = ("arm", "solver", "ms/pose, 1 per call, median (× EAIK)", "ms/pose, batch (× EAIK)",
              "solutions/pose (err<1e-6)", "max", "within 1e-3", "missed q", "max pose error")
    widths = [max(len(str(r[i])) for r in [header, *rows]) for i in range(len(header))]
    for row in [header, *rows]:
        print("  ".join(str(cell).ljust(width) for cell, width in zip(row, widths)))
    first = float(np.median(firsts))
    print(f"\ndhkin general6r, first pose of a new arm (set-up included), median of "
          f"{len(firsts)} arms: {first * 1e3:.2f} ms ({ratio(first, eaik)})")
    n, missed, per_pose, histogram = no_miss(args.poses, rng)
    print(f"\nno-miss run: {n} random poses over {n // 500} random 6R arms, batched: "
          f"{missed} generating q missed, {per_pose * 1e3:.3f} ms/pose ({ratio(per_pose, eaik)})")
    print("solutions per pose (count: poses): "
          + ", ".join(f"{k}: {v}" for k, v in enumerate(histogram) if v))
    gc.unfreeze()  # let the interpreter's shutdown see rtb's objects again


if __name__ == "__main__":
    main()
