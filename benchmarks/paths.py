"""IK along Cartesian paths: time, largest joint step, total joint motion (issue 17).

For the PUMA 560 and the UR5 (with their joint limits) and two paths of N waypoints
each — a straight line and a half-circle arc of the tool turning with it — this
prints, side by side:

- dhkin ``robot.ik_path(poses, q_start)``: every IK solution of every waypoint, the
  path of fewest breaks and least motion (dynamic programming), in one call;
- the greedy choice: ``robot.ik(poses)`` and, waypoint after waypoint, the solution
  nearest (L2, as the IK returns the angles) to the previous one
  (``IKResult.nearest``), as users of per-pose IK do;
- roboticstoolbox-python's ``ikine_LM`` seeded from the previous waypoint's solution
  (``pip install ".[compare]"``): its failures and largest step;
- ssik (``pip install ssik``, where it installs): ``Manipulator.solve`` with
  ``q_seed`` = the previous solution and ``max_solutions=1`` (its tracking idiom),
  and its ``solve_path`` where the arm has a chart.

Largest step is the largest |Δq| of one joint between consecutive waypoints (L∞),
as the values are returned (a 2π wrap counts as the jump a controller would make),
in rad; "flips" counts steps over 0.5 rad; total motion is the sum of the L∞ steps.
For scale, EAIK's per-pose PUMA call (``benchmarks/ik.py``) is timed in the same run:
the target of issue 17 is 1,000 waypoints in 20 ms where that call takes 3.8 µs.
Times are the best of three runs (one run for rtb and ssik, which take seconds).

Usage: ``python benchmarks/paths.py [--waypoints 1000]``
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import time
import warnings
from pathlib import Path

import numpy as np

import dhkin

REPEAT = 3
FLIP = 0.5
"""A step larger than this [rad] counts as a flip (the default ``max_step`` of ik_path)."""

CONFIGURATIONS = {
    "puma560": (np.array([0.1, 0.3, -0.2, 0.4, 0.5, 3.0]),
                np.array([0.4, 0.5, -0.5, 0.6, 0.7, 3.4])),
    "ur5": (np.array([0.3, -1.2, 1.4, -0.6, 1.3, 3.0]),
            np.array([0.8, -1.0, 1.1, -0.4, 1.1, 3.4])),
}
"""Start and end of each line; the last joint crosses ±π, where nearest-solution choices
wrap or flip."""


def best_time(run, repeat: int = REPEAT):
    best, result = float("inf"), None
    for _ in range(repeat):
        start = time.perf_counter()
        result = run()
        best = min(best, time.perf_counter() - start)
    return best, result


def measures(q: np.ndarray, q_start: np.ndarray) -> tuple[float, float, int]:
    """(largest L∞ step, total motion, steps over FLIP) of the rows that have a value."""
    rows = q[~np.isnan(q).any(axis=1)]
    steps = np.abs(np.diff(np.vstack([q_start, rows]), axis=0)).max(axis=1)
    return float(steps.max()), float(steps.sum()), int((steps > FLIP).sum())


def paths(robot: dhkin.Robot, name: str, count: int) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    qa, qb = CONFIGURATIONS[name]
    T = robot.fk(qa)
    line = dhkin.path.line(T, robot.fk(qb), count)
    arc = dhkin.path.arc(T, T[:3, 3] + np.array([0.1, 0.0, 0.0]), [0, 0, 1], np.pi, count)
    return {"line": (line, qa), "arc": (arc, qa)}


def row(label: str, seconds: float, count: int, measured: tuple[float, float, int],
        note: str = "") -> str:
    largest, motion, flips = measured
    return (f"  {label:<40s} {seconds * 1e3:>9.2f} {seconds / count * 1e6:>8.2f} "
            f"{largest:>9.4f} {motion:>9.3f} {flips:>6d}  {note}")


def bench_dhkin(robot, poses, q_start):
    robot.ik_path(poses[:10], q_start=q_start)  # compile the kernels
    seconds, path = best_time(lambda: robot.ik_path(poses, q_start=q_start))
    note = f"{len(path.breaks)} break(s)" + (f": {path.breaks[0][1][:60]}..." if path.breaks
                                              else "")
    return row("dhkin robot.ik_path (every solution, DP)", seconds, len(poses),
               measures(path.q, q_start), note)


def bench_greedy(robot, poses, q_start):
    def greedy():
        result = robot.ik(poses)
        chosen = [q_start]
        for k in range(len(result)):
            found = result[k]
            chosen.append(found.nearest(chosen[-1]) if len(found) else chosen[-1])
        return np.array(chosen[1:])

    seconds, q = best_time(greedy)
    return row("greedy: robot.ik + nearest (L2)", seconds, len(poses), measures(q, q_start))


def bench_rtb(robot, poses, q_start):
    try:
        from spatialmath import SE3
    except ImportError:
        return "  roboticstoolbox-python: not installed"
    arm = robot.to_rtb()

    def follow():
        q, failed, previous = [], 0, q_start
        for T in poses:
            solution = arm.ikine_LM(SE3(T, check=False), q0=previous)
            if solution.success:
                previous = np.asarray(solution.q, dtype=float)
            else:
                failed += 1
            q.append(previous if solution.success else np.full(robot.n, np.nan))
        return np.array(q), failed

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        seconds, (q, failed) = best_time(follow, 1)
    error = np.abs(robot.fk(q[~np.isnan(q).any(axis=1)]) - poses[~np.isnan(q).any(axis=1)]).max()
    return row("rtb ikine_LM seeded from previous", seconds, len(poses), measures(q, q_start),
               f"{failed} failure(s), worst |fk - T| {error:.1e}")


def bench_ssik(robot, poses, q_start):
    try:
        import ssik
    except ImportError:
        return ["  ssik: not installed"]
    table = robot.table
    arm = ssik.Manipulator.from_dh(table[:, 1], table[:, 0], table[:, 2], limits=robot.qlim.T)

    def track():
        q, previous = [], q_start
        for T in poses:
            found = arm.solve(T, q_seed=previous, max_solutions=1)
            if found:
                previous = np.asarray(found[0].q, dtype=float)
            q.append(previous if found else np.full(robot.n, np.nan))
        return np.array(q)

    arm.solve(poses[0], q_seed=q_start, max_solutions=1)
    seconds, q = best_time(track, 1)
    lines = [row("ssik solve(q_seed=previous, 1 solution)", seconds, len(poses),
                 measures(q, q_start))]
    try:
        seconds, tracked = best_time(lambda: arm.solve_path(poses, q0=q_start), 1)
        label = next(iter(tracked.tracks))  # the track through q0
        q = np.asarray(tracked.q(label), dtype=float)[:len(poses)]
        lines.append(row("ssik solve_path(q0)", seconds, len(poses), measures(q, q_start),
                         f"stopped at {tracked.stopped_at}"))
    except Exception as error:  # an arm without a chart, or an API change
        lines.append(f"  ssik solve_path: {type(error).__name__}: {str(error)[:70]}")
    return lines


def eaik_per_pose_us() -> str:
    """EAIK's PUMA call time per pose, as benchmarks/ik.py measures it."""
    spec = importlib.util.spec_from_file_location("bench_ik", Path(__file__).with_name("ik.py"))
    assert spec is not None
    assert spec.loader is not None
    bench_ik = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench_ik)
    robot = bench_ik.unlimited(dhkin.models.puma560())
    _, T = bench_ik.poses(robot, 2000)
    try:
        solver, M = bench_ik.eaik_robot(robot)
    except ImportError:
        return "EAIK: not installed"
    T_e = T.copy()
    T_e[:, :3, :3] = T[:, :3, :3] @ M[:3, :3].T
    elapsed, _ = bench_ik.best_time(lambda: [solver.IK(T_e[k]) for k in range(2000)], 2000)
    dhkin_batch, _ = bench_ik.best_time(lambda: robot.ik(T), 2000)
    return (f"for scale: EAIK IK(T) per PUMA pose {elapsed * 1e6:.2f} us; dhkin robot.ik batch "
            f"{dhkin_batch * 1e6:.2f} us per pose (same run)")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--waypoints", type=int, default=1000)
    parser.add_argument("--no-others", action="store_true",
                        help="dhkin and the greedy choice only (no rtb, ssik).")
    args = parser.parse_args()
    # steady state: the compiled closed form at every size (a fresh process would run a
    # 1,000-pose path on the NumPy path, which costs less than compiling it: issue 15)
    dhkin.compile(["closed-form"])
    print(f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} CPUs "
          "(timings on a shared machine scale with it)")
    print(f"  {'':40s} {'ms':>9s} {'us/pt':>8s} {'max step':>9s} {'motion':>9s} {'flips':>6s}")
    for name in ("puma560", "ur5"):
        robot = dhkin.models.get(name)
        for label, (poses, q_start) in paths(robot, name, args.waypoints).items():
            print(f"{name}, {label} of {len(poses)} waypoints")
            print(bench_dhkin(robot, poses, q_start))
            print(bench_greedy(robot, poses, q_start))
            if not args.no_others:
                print(bench_rtb(robot, poses, q_start))
                for line in bench_ssik(robot, poses, q_start):
                    print(line)
    print(eaik_per_pose_us())
    print(f"load average {os.getloadavg()[0]:.2f} at the end")


if __name__ == "__main__":
    main()
