"""Closed-form inverse kinematics: time per pose, solutions per pose, worst error (issue 3).

For the PUMA 560, the UR5 and the Stanford arm (joint limits removed, so that
every library solves the same problem) this prints, side by side:

- dhkin, one pose per call (``robot.ik(T)``) and one call for a batch of N poses,
  with every solution checked by forward kinematics (the default) and without
  (``check=False``, as the other libraries return their solutions);
- EAIK (``eaik``), its C++ solver called per pose and its batched call;
- ik-geo (``ik_geo``), per pose;
- roboticstoolbox-python's ``analytic_ik().solve`` per pose (after its symbolic
  derivation, whose time is printed too).

The reference libraries are used where installed (``pip install ".[compare]"``,
then ``python benchmarks/ik.py``). EAIK and ik-geo solve revolute chains only (no Stanford arm).
Worst error is the largest |fk(q) - T| entry over every returned solution,
measured with dhkin's forward kinematics. Times are the best of three runs. Beside
each time is its ratio to EAIK's PUMA 560 call per pose, measured in the same run (at
the start and at the end, the faster taken), so that figures from different machines
(or a loaded one) compare; without EAIK the column is empty.

Usage: ``python benchmarks/ik.py [--batch 100000] [--single 2000] [--skip rtb,ik-geo]``
"""

from __future__ import annotations

import argparse
import gc
import os
import time

import numpy as np

import dhkin
import dhkin.ik.closed_form  # dhkin.ik.closed_form.plan_of below
from dhkin.ik.structure import chain_of


def unlimited(robot: dhkin.Robot) -> dhkin.Robot:
    joints = []
    for joint in robot.joints:
        fields = {"a": joint.a, "alpha": joint.alpha, "offset": joint.offset, "name": joint.name}
        fields["d" if joint.kind == "R" else "theta"] = joint.d if joint.kind == "R" else joint.theta
        joints.append(type(joint)(**fields))
    return robot.replace(joints=tuple(joints))


def poses(robot: dhkin.Robot, count: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    revolute = np.array([kind == "R" for kind in robot.kinds])
    q = rng.uniform(np.where(revolute, -np.pi, 0.3), np.where(revolute, np.pi, 1.0),
                    size=(count, robot.n))
    return q, robot.fk(q)


def worst(robot: dhkin.Robot, q: np.ndarray, T: np.ndarray) -> float:
    """Largest |fk(q) - T| over solutions q (K, n) of targets T (K, 4, 4)."""
    if len(q) == 0:
        return float("nan")
    return float(np.max(np.abs(robot.fk(q) - T)))


REPEAT = 3
"""Each timing is the best of this many runs (the machine is shared)."""


def best_time(run, count: int, clock=time.perf_counter) -> tuple[float, object]:
    """Best time per item of ``run()`` over REPEAT runs by ``clock`` (the wall clock, or
    ``time.process_time`` for CPU time), and the last result."""
    best, result = float("inf"), None
    for _ in range(REPEAT):
        start = clock()
        result = run()
        best = min(best, (clock() - start) / count)
    return best, result


YARDSTICK: list[float] = []
"""EAIK's PUMA 560 call per pose [µs], each time it was measured in this run."""


def row(label: str, per_pose_us: float, solutions: float, error: float, note: str = "") -> str:
    ratio = f"{per_pose_us / min(YARDSTICK):>8.2f}x" if YARDSTICK else f"{'':>9s}"
    return (f"  {label:<34s} {per_pose_us:>10.2f} {ratio} {solutions:>10.2f} {error:>12.1e}"
            f"  {note}")


def measure_yardstick(single: int, clock=time.perf_counter, into: list[float] | None = None
                      ) -> None:
    """EAIK's PUMA 560 call per pose [µs] (``benchmarks/ik.py``'s unit) by ``clock``, into
    ``into`` (:data:`YARDSTICK` by default)."""
    robot = unlimited(dhkin.models.puma560())
    _, T = poses(robot, single)
    try:
        solver, M = eaik_robot(robot)
    except ImportError:
        return
    T_e = T.copy()
    T_e[:, :3, :3] = T[:, :3, :3] @ M[:3, :3].T
    elapsed, _ = best_time(lambda: [solver.IK(T_e[k]) for k in range(single)], single, clock)
    (YARDSTICK if into is None else into).append(elapsed * 1e6)


def bench_dhkin(robot, T, single):
    if os.environ.get("DHKIN_NUMBA") != "0":
        dhkin.compile(["closed-form"])  # steady state: the compiled kernels, at every size
    robot.ik(T[0])
    robot.ik(T[:300])  # warm up both kernels
    lines = []
    elapsed, results = best_time(lambda: [robot.ik(T[k]) for k in range(single)], single)
    q = np.concatenate([r.q for r in results])
    targets = np.concatenate([np.broadcast_to(T[k], (len(r), 4, 4)) for k, r in enumerate(results)])
    lines.append(row("dhkin robot.ik(T), one pose", elapsed * 1e6,
                     np.mean([len(r) for r in results]), worst(robot, q, targets)))
    elapsed, batch = best_time(lambda: robot.ik(T), len(T))
    rows = np.nonzero(batch.valid)
    lines.append(row(f"dhkin robot.ik(Ts), batch of {len(T)}", elapsed * 1e6,
                     float(batch.count.mean()), worst(robot, batch.q[rows], T[rows[0]])))
    elapsed, fast = best_time(lambda: robot.ik(T, check=False), len(T))
    rows = np.nonzero(fast.valid)
    lines.append(row("  same, check=False (no fk check)", elapsed * 1e6,
                     float(fast.count.mean()), worst(robot, fast.q[rows], T[rows[0]])))
    return lines, batch.count


def eaik_robot(robot):
    from eaik.IK_HP import HPRobot

    chain = chain_of(robot)
    P = np.vstack([chain.points[0], np.diff(chain.points, axis=0), chain.M[:3, 3] - chain.points[-1]])
    return HPRobot(chain.axes.copy(), P), chain.M


def bench_eaik(robot, T, single, dh_count):
    try:
        solver, M = eaik_robot(robot)
    except ImportError:
        return ["  EAIK: not installed"]
    T_e = T.copy()
    T_e[:, :3, :3] = T[:, :3, :3] @ M[:3, :3].T
    lines = []
    elapsed, found = best_time(lambda: [solver.IK(T_e[k]) for k in range(single)], single)
    exact = [np.asarray(s.Q)[~np.asarray(s.is_LS, dtype=bool)] for s in found]
    q = np.concatenate([e for e in exact if len(e)])
    targets = np.concatenate([np.broadcast_to(T[k], (len(e), 4, 4)) for k, e in enumerate(exact)])
    counts = np.array([len(e) for e in exact])
    agree = np.mean(counts == dh_count[:single])
    lines.append(row("EAIK IK(T) per pose (C++)", elapsed * 1e6, counts.mean(),
                     worst(robot, q, targets), f"count = dhkin's on {agree:.1%} of poses"))
    elapsed, _ = best_time(lambda: solver.IK_batched(T_e, 4), len(T))
    lines.append(row("EAIK IK_batched (4 threads)", elapsed * 1e6, float("nan"), float("nan")))
    return lines


def bench_ik_geo(robot, T, single, family):
    try:
        from ik_geo import Robot as GeoRobot
    except ImportError:
        return ["  ik-geo: not installed"]
    chain = chain_of(robot)
    points = chain.points.copy()
    plan = dhkin.ik.closed_form.plan_of(robot)
    if family == "spherical-wrist":  # ik-geo wants the wrist axes through one point: p45 = p56 = 0
        points[3:] = plan.point
    P = np.vstack([points[0], np.diff(points, axis=0), chain.M[:3, 3] - points[-1]])
    P[np.abs(P) < 1e-12] = 0.0
    make = {"spherical-wrist": GeoRobot.spherical_two_parallel,
            "three-parallel": GeoRobot.three_parallel_two_intersecting}[family]
    solver = make(chain.axes.tolist(), P.tolist())
    R = np.swapaxes(T[:, :3, :3] @ chain.M[:3, :3].T, -1, -2)  # ik-geo takes the columns
    elapsed, found = best_time(
        lambda: [solver.get_ik(R[k].tolist(), T[k, :3, 3].tolist()) for k in range(single)], single)
    exact = [np.array([q for q, ls in f if not ls]).reshape(-1, 6) for f in found]
    q = np.concatenate([e for e in exact if len(e)])
    targets = np.concatenate([np.broadcast_to(T[k], (len(e), 4, 4)) for k, e in enumerate(exact)])
    return [row("ik-geo get_ik per pose (Rust)", elapsed * 1e6,
                np.mean([len(e) for e in exact]), worst(robot, q, targets))]


def bench_rtb(robot, T, single):
    try:
        import roboticstoolbox as rtb
        from spatialmath import SE3
    except ImportError:
        return ["  roboticstoolbox-python: not installed"]
    links = [rtb.RevoluteDH(a=j.a, alpha=j.alpha, d=j.d, offset=j.offset) if j.kind == "R"
             else rtb.PrismaticDH(a=j.a, alpha=j.alpha, theta=j.theta, offset=j.offset,
                                  qlim=[-10.0, 10.0])
             for j in robot.joints]
    arm = rtb.DHRobot(links, base=SE3(robot.base), tool=SE3(robot.tool), name=robot.name)
    start = time.perf_counter()
    try:
        solver = arm.analytic_ik()
    except Exception as error:
        return [f"  rtb analytic_ik: {type(error).__name__}: {error}"]
    derivation = time.perf_counter() - start
    # the derivation leaves millions of SymPy objects alive; frozen, the garbage
    # collector stops walking them during this and the later arms' timings
    gc.collect()
    gc.freeze()
    count = min(single, 200)
    elapsed, found = best_time(
        lambda: [solver.solve(T[k], joint_limits=False) for k in range(count)], count)
    q = [np.asarray(f.q).reshape(-1, robot.n) for f in found]
    allq = np.concatenate([x for x in q if len(x)])
    targets = np.concatenate([np.broadcast_to(T[k], (len(x), 4, 4)) for k, x in enumerate(q)])
    return [row("rtb analytic_ik().solve per pose", elapsed * 1e6, np.mean([len(x) for x in q]),
                worst(robot, allq, targets), f"derivation {derivation:.1f} s")]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--batch", type=int, default=100_000)
    parser.add_argument("--single", type=int, default=2000)
    parser.add_argument("--skip", default="", help="libraries to leave out: rtb, ik-geo")
    args = parser.parse_args()
    skip = set(filter(None, args.skip.split(",")))
    print(f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} CPUs "
          "(timings on a shared machine scale with it)")
    measure_yardstick(args.single)
    print(f"{'':36s} {'us/pose':>10s} {'x EAIK':>9s} {'sol/pose':>10s} {'worst err':>12s}")
    for name in ("puma560", "ur5", "stanford"):
        robot = unlimited(dhkin.models.get(name))
        plan = dhkin.ik.closed_form.plan_of(robot)
        _, T = poses(robot, args.batch)
        print(f"{name}  ({plan.description})")
        lines, counts = bench_dhkin(robot, T, args.single)
        for line in lines:
            print(line)
        if "P" not in robot.kinds:
            for line in bench_eaik(robot, T, args.single, counts):
                print(line)
            for line in [] if "ik-geo" in skip else bench_ik_geo(robot, T, args.single,
                                                                  plan.family):
                print(line)
        for line in [] if "rtb" in skip else bench_rtb(robot, T, args.single):
            print(line)
    measure_yardstick(args.single)
    if YARDSTICK:
        print("EAIK's PUMA 560 call (the x EAIK unit): "
              + ", ".join(f"{t:.2f}" for t in YARDSTICK) + " us at the start, at the end")
    print(f"load average {os.getloadavg()[0]:.2f} at the end")
    gc.unfreeze()  # let the interpreter's shutdown see rtb's objects again


if __name__ == "__main__":
    main()
