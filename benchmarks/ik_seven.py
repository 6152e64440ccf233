"""Seven-joint arms: a locked joint in closed form, and the global nearest (issue 18, item 7).

For the Franka Panda with q7 locked and the Kinova Gen3 with q1 locked (the joint
whose locking leaves the Gen3 a compiled closed form), joint limits removed for the
locked-joint rows (EAIK has none), this prints, per pose:

- dhkin ``robot.ik(T, fixed={k: v})``, one pose per call and one call for a batch:
  solutions per pose and the worst error (largest |fk(q) - T| entry over every
  solution, by dhkin's forward kinematics);
- EAIK's locked-joint solver (``eaik.IK_HP.HPRobot(H, P, fixed_axes=[(k - 1, v)])``,
  the same joint lines as dhkin's ``chain_of``), per pose and batched, where installed;
- the numerical solvers, one solution each from a q_near 0.3 rad (normal, per joint)
  from the configuration: dhkin's ``method="numeric"`` and roboticstoolbox-python's
  ``ikine_LM``;
- the global nearest (``robot.ik(T, q_near=...)``, :mod:`dhkin.ik.redundant`) per pose
  single and batched, and over ``--cases`` random cases how often it is strictly nearer
  (by more than 1e-9 rad) to q_near than dhkin's numerical answer, and whether it is
  ever farther.

For the KUKA iiwa 14 at one arm angle (``robot.ik(T, arm_angle=psi)``, the S-R-S arm's
closed form of :mod:`dhkin.ik.srs`, limits removed), one pose per call and batched, beside
EAIK's locked-joint solver with q3 locked (the nearest problem its Python API offers:
EAIK has no arm angle).

ssik (``pip install ssik``; its prebuilt artifacts ``ssik.prebuilt.franka.panda_ik`` and
``ssik.prebuilt.kuka.iiwa14_ik``, whose forward kinematics equal dhkin's ``models.panda``
and ``models.iiwa14``), the strongest every-solution peer for 7R arms: ``solve(T)``
returns a sampled set of the self-motion (the Panda swept over a locked joint, the iiwa
over the swivel angle), within the joint limits, per pose; its solutions per pose and
worst error by dhkin's forward kinematics are printed beside its time. Its prebuilt arms
need no derivation (a ``Manipulator.from_dh`` arm would: that route is not timed; a
solve slower than :data:`SSIK_CAP` seconds is skipped with a message). ssik's Gen3
artifact is another geometry (its URDF, 0.3 mm from dhkin's ``models.gen3``): not
compared. What ssik offers that dhkin does not: a ``TolerancePolicy`` (one tolerance
per subproblem stage, set per call), ``explain=True`` (a ``Diagnostic`` of the dispatch
and of which filter dropped each candidate), ``solve_path``/``Tracker`` (a path followed
on one branch of the self-motion, with a rate limit), ``seed_tolerance`` (a hard bound
on the move from ``q_seed``) and a T-perturbation rescue at degenerate poses.

Poses come from random q inside the joint limits with the locked joint at its value.
Times are the best of three runs; the machine may be shared (the load is printed).
Each is also given as a multiple of EAIK's PUMA 560 call measured in the same run (the
yardstick the targets of issue 18 are set in). The locked-joint batch rows also say how
many of the batch's poses the closed form's compiled kernel hands to its NumPy reference
(delicate: two solutions within its margin), time the batch without them, and give
dhkin's batch as a multiple of EAIK's ``IK_batched`` (one thread). ``--threads 1`` runs
dhkin's compiled kernels on one thread (``numba.set_num_threads``), as EAIK's batch row
runs; with ``--cpu`` the CPU time of every thread counts.

Usage: ``python benchmarks/ik_seven.py [--batch 1000] [--single 200] [--cases 1000] [--cpu]
[--threads N]``
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

import dhkin
from dhkin.ik.structure import chain_of
from ik import best_time as best_of_runs  # benchmarks/ik.py's timing: best of REPEAT runs

LOCKED = {"panda": (7, 0.3), "gen3": (1, 0.3)}

ARM_ANGLE = ("iiwa14", 0.5, 3)
"""The S-R-S arm, its arm angle [rad], and the joint EAIK locks in its place (at q3 = the
same number)."""

SSIK = {"panda": "ssik.prebuilt.franka.panda_ik", "iiwa14": "ssik.prebuilt.kuka.iiwa14_ik"}
"""ssik's prebuilt artifacts of dhkin's models (the same forward kinematics)."""

SSIK_CAP = 5.0
"""Longest first ssik solve [s] before its rows are skipped (the script never hangs on it)."""

CPU = [False]
"""``--cpu``: time by ``time.process_time`` (the CPU time of every thread of this process)
instead of the wall clock, for a machine shared with other work."""


def best_time(run, count: int) -> tuple[float, object]:
    """Best time per item of ``run()`` over REPEAT runs (wall clock, or CPU with ``--cpu``),
    and the last result."""
    return best_of_runs(run, count, time.process_time if CPU[0] else time.perf_counter)


YARDSTICK = [float("nan")]
"""EAIK's PUMA 560 call per pose [µs] in this run (:func:`yardstick`): every time is also
given as a multiple of it, the figure to compare across machines."""


def row(label: str, per_pose_us: float, solutions: float, error: float, note: str = "") -> str:
    return (f"  {label:<40s} {per_pose_us:>10.1f} {per_pose_us / YARDSTICK[0]:>8.1f}x "
            f"{solutions:>9.2f} {error:>11.1e}  {note}")


def yardstick(single: int) -> str:
    """EAIK's PUMA 560 call (``benchmarks/ik.py``'s ``eaik_robot``), one pose per call."""
    try:
        from ik import eaik_robot

        solver, M = eaik_robot(dhkin.models.puma560())
    except ImportError:
        return "EAIK not installed: no yardstick"
    T = dhkin.models.puma560().fk(configurations(dhkin.models.puma560(), single))
    T[:, :3, :3] = T[:, :3, :3] @ M[:3, :3].T
    YARDSTICK[0], _ = best_time(lambda: [solver.IK(T[i]) for i in range(single)], single)
    YARDSTICK[0] *= 1e6
    return f"EAIK's PUMA 560 IK(T) per pose (the yardstick): {YARDSTICK[0]:.2f} us"


def configurations(robot: dhkin.Robot, count: int, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    lower, upper = np.where(np.isfinite(robot.qlim), robot.qlim, [[-np.pi], [np.pi]])
    return rng.uniform(lower, upper, size=(count, robot.n))


def unlimited(robot: dhkin.Robot) -> dhkin.Robot:
    """The same arm without joint limits (EAIK returns every solution, limits or not)."""
    return robot.replace(joints=tuple(type(joint)(**{
        field: getattr(joint, field) for field in ("a", "alpha", "offset", "name")},
        **({"d": joint.d} if joint.kind == "R" else {"theta": joint.theta}))
        for joint in robot.joints))


def worst(robot: dhkin.Robot, q: np.ndarray, T: np.ndarray) -> float:
    return float(np.max(np.abs(robot.fk(q) - T))) if len(q) else float("nan")


def bench_dhkin(robot, T, single, label, **options):
    """dhkin ``robot.ik(T, **options)``, one pose per call and one call for a batch: two
    rows, ``label`` naming the call; the batch's time per pose [us] in :data:`BATCH`."""
    robot.ik(T[0], **options)
    robot.ik(T[:50], **options)  # compile and cache
    lines = []
    elapsed, results = best_time(lambda: [robot.ik(T[i], **options) for i in range(single)],
                                 single)
    q = np.concatenate([r.q for r in results])
    targets = np.concatenate([np.broadcast_to(T[i], (len(r), 4, 4))
                              for i, r in enumerate(results)])
    lines.append(row(f"dhkin {label} one pose", elapsed * 1e6,
                     np.mean([len(r) for r in results]), worst(robot, q, targets),
                     results[0].method[:60]))
    elapsed, batch = best_time(lambda: robot.ik(T, **options), len(T))
    BATCH[0] = elapsed * 1e6
    rows = np.nonzero(batch.valid)
    lines.append(row(f"dhkin same, batch of {len(T)}", elapsed * 1e6, float(batch.count.mean()),
                     worst(robot, batch.q[rows], T[rows[0]])))
    return lines


def bench_locked(robot, T, k, value, single):
    """:func:`bench_dhkin` with joint ``k`` locked at ``value``, and the batch again without
    its delicate poses (:func:`delicate`): the rows, and the two batches' times per pose."""
    lines = bench_dhkin(robot, T, single, f"ik(T, fixed={{{k}: {value}}})", fixed={k: value})
    hard = delicate(robot, T, k, value)
    clean = T[~hard]
    elapsed, _ = best_time(lambda: robot.ik(clean, fixed={k: value}), len(clean))
    lines.append(row(f"dhkin same, {len(clean)} not delicate", elapsed * 1e6, float("nan"),
                     float("nan"), f"{int(hard.sum())} of {len(T)} delicate (closed form's "
                     "NumPy redo)"))
    return lines, (BATCH[0], elapsed * 1e6)


BATCH = [float("nan")]
"""The time per pose [us] of :func:`bench_dhkin`'s last batch."""


def delicate(robot, T, k, value):
    """(N,) the poses that the closed form's compiled kernel leaves to its NumPy reference
    (two solutions within its margin, a singular pose), with joint k locked at ``value``."""
    from dhkin.ik import closed_form, locked

    part = locked.fold(robot, {k: np.array(value)})
    plan = closed_form.plan_of(part.chain)
    fast = closed_form.compiled_plan(part.chain, plan, len(T))
    if fast is None:
        return np.zeros(len(T), dtype=bool)
    return closed_form._kernels().run(*fast, locked._solve_frame(part, T), None, True).delicate


def bench_eaik(robot, T, k, value, single, batches=None):
    """EAIK's locked-joint solver, per pose and batched; ``batches`` (dhkin's batch per
    pose [us], all poses and those not delicate) given, the batch row says their ratios."""
    try:
        from eaik.IK_HP import HPRobot
    except ImportError:
        return ["  EAIK: not installed"]
    chain = chain_of(robot)
    P = np.vstack([chain.points[0], np.diff(chain.points, axis=0),
                   chain.M[:3, 3] - chain.points[-1]])
    try:
        solver = HPRobot(chain.axes.copy(), P, fixed_axes=[(k - 1, value)])
    except Exception as error:  # EAIK refuses kinematics it has no decomposition for
        return [f"  EAIK HPRobot(fixed_axes=[({k - 1}, {value})]): {type(error).__name__}: "
                f"{error}"]
    T_e = T.copy()
    T_e[:, :3, :3] = T[:, :3, :3] @ chain.M[:3, :3].T
    elapsed, found = best_time(lambda: [solver.IK(T_e[i]) for i in range(single)], single)
    exact = [np.asarray(s.Q)[~np.asarray(s.is_LS, dtype=bool)].reshape(-1, robot.n)
             for s in found]
    q = np.concatenate([e for e in exact if len(e)]) if any(len(e) for e in exact) \
        else np.zeros((0, robot.n))
    targets = np.concatenate([np.broadcast_to(T[i], (len(e), 4, 4))
                              for i, e in enumerate(exact)]) if len(q) else np.zeros((0, 4, 4))
    lines = [row("EAIK IK(T) per pose (C++), locked", elapsed * 1e6,
                 np.mean([len(e) for e in exact]), worst(robot, q, targets))]
    elapsed, _ = best_time(lambda: solver.IK_batched(T_e, 1), len(T))
    eaik = elapsed * 1e6
    note = "" if batches is None else (f"dhkin's batch {batches[0] / eaik:.2f}x of it, "
                                       f"without the delicate poses {batches[1] / eaik:.2f}x")
    lines.append(row("EAIK IK_batched (1 thread)", eaik, float("nan"), float("nan"), note))
    return lines


def bench_arm_angle(robot, T, psi, single):
    """dhkin ``robot.ik(T, arm_angle=psi)``, one pose per call and one call for a batch."""
    return bench_dhkin(robot, T, single, f"ik(T, arm_angle={psi})", arm_angle=psi)


def bench_ssik(name, robot, T, single):
    """ssik's prebuilt artifact of ``name``: ``solve(T)`` per pose (its sampled solution set
    within the joint limits), solutions per pose and the worst error by dhkin's fk."""
    import importlib

    try:
        artifact = importlib.import_module(SSIK[name])
    except ImportError:
        return ["  ssik: not installed"]
    start = time.perf_counter()
    first = artifact.solve(T[0])  # its native extension loads on the first call
    if time.perf_counter() - start > SSIK_CAP:
        return [f"  ssik {SSIK[name]}.solve: first call over {SSIK_CAP:.0f} s, skipped"]
    count = min(single, 50)
    start = time.perf_counter()
    artifact.solve(T[1 % len(T)])
    if (time.perf_counter() - start) * count * 3 > 20 * SSIK_CAP:  # keep the row under ~100 s
        count = max(1, int(20 * SSIK_CAP / (3 * (time.perf_counter() - start))))
    elapsed, found = best_time(lambda: [artifact.solve(T[i]) for i in range(count)], count)
    found = found or [first]
    q = [np.array([s.q for s in solutions]).reshape(-1, robot.n) for solutions in found]
    solved = [i for i, x in enumerate(q) if len(x)]
    error = worst(robot, np.concatenate([q[i] for i in solved]),
                  np.concatenate([np.broadcast_to(T[i], (len(q[i]), 4, 4)) for i in solved])) \
        if solved else float("nan")
    return [row(f"ssik {SSIK[name].rsplit('.', 1)[1]}.solve per pose", elapsed * 1e6,
                np.mean([len(x) for x in q]), error,
                f"sampled self-motion within the limits, {count} poses")]


def bench_numeric(robot, T, q_near, single):
    lines = []
    elapsed, results = best_time(
        lambda: [robot.ik(T[i], q_near=q_near[i], method="numeric") for i in range(single)],
        single)
    q = np.concatenate([r.q[:1] for r in results])
    lines.append(row("dhkin method='numeric' one pose", elapsed * 1e6,
                     np.mean([len(r) > 0 for r in results]),
                     worst(robot, q, T[[i for i, r in enumerate(results) if len(r)]])))
    try:
        from spatialmath import SE3
    except ImportError:
        return [*lines, "  roboticstoolbox-python: not installed"]
    arm = robot.to_rtb()
    count = min(single, 100)
    elapsed, found = best_time(
        lambda: [arm.ikine_LM(SE3(T[i], check=False), q0=q_near[i]) for i in range(count)],
        count)
    good = [i for i, f in enumerate(found) if f.success]
    q = np.array([found[i].q for i in good]).reshape(-1, robot.n)
    lines.append(row("rtb ikine_LM one pose", elapsed * 1e6, len(good) / count,
                     worst(robot, q, T[good])))
    return lines


def bench_nearest(robot, T, q_near, single, cases):
    from dhkin.ik import numeric

    robot.ik(T[0], q_near=q_near[0])
    robot.ik(T[:50], q_near=q_near[:50])  # a batch's kernels too (threads, loaded once)
    lines = []
    elapsed, results = best_time(
        lambda: [robot.ik(T[i], q_near=q_near[i]) for i in range(single)], single)
    q = np.concatenate([r.q for r in results])
    lines.append(row("dhkin global nearest one pose", elapsed * 1e6,
                     np.mean([len(r) for r in results]), worst(robot, q, T[:single]),
                     results[0].method[:60]))
    N = min(cases, len(T))
    clock = time.process_time if CPU[0] else time.perf_counter
    start = clock()
    batch = robot.ik(T[:N], q_near=q_near[:N])
    elapsed = (clock() - start) / N
    answer = numeric.solve(robot, T[:N], q_near=q_near[:N])
    d_global = np.linalg.norm(batch.q[:, 0] - q_near[:N], axis=-1)
    d_numeric = np.where(answer.count > 0,
                         np.linalg.norm(answer.q[:, 0] - q_near[:N], axis=-1), np.inf)
    nearer = int(np.sum(d_global < d_numeric - 1e-9))
    farther = int(np.sum(d_global > d_numeric + 1e-12))
    both = np.isfinite(d_numeric) & np.isfinite(d_global)
    rows = np.nonzero(batch.valid)
    lines.append(row(f"dhkin global nearest, batch of {N}", elapsed * 1e6,
                     float(batch.count.mean()), worst(robot, batch.q[rows], T[:N][rows[0]]),
                     f"strictly nearer than numeric on {nearer}/{N} "
                     f"(numeric found none on {int(np.sum(~np.isfinite(d_numeric)))}), "
                     f"farther on {farther}, mean gain "
                     f"{np.mean(np.maximum(d_numeric - d_global, 0)[both]):.3g} rad"))
    return lines


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--batch", type=int, default=1000)
    parser.add_argument("--single", type=int, default=200)
    parser.add_argument("--cases", type=int, default=1000)
    parser.add_argument("--cpu", action="store_true",
                        help="time by CPU time (process_time), not the wall clock")
    parser.add_argument("--threads", type=int, default=0,
                        help="threads of dhkin's compiled kernels (numba); 0: numba's default")
    args = parser.parse_args()
    CPU[0] = args.cpu
    if args.threads:
        import numba

        numba.set_num_threads(args.threads)
    dhkin.compile(["closed-form", "numeric"])  # steady state: compiled kernels at every size (issue 15's rule
    # would keep small calls on NumPy in a fresh process)
    print(f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} CPUs "
          "(timings on a shared machine scale with it)")
    print(yardstick(args.single))
    print(f"{'':42s} {'us/pose':>10s} {'x PUMA':>9s} {'sol/pose':>9s} {'worst err':>11s}")
    for name, (k, value) in LOCKED.items():
        robot = dhkin.models.get(name)
        q = configurations(robot, max(args.batch, args.cases))
        q_locked = q.copy()
        q_locked[:, k - 1] = value
        T = robot.fk(q_locked[:args.batch])
        print(f"{name}, q{k} locked at {value} (joint limits removed, as EAIK has none)")
        free = unlimited(robot)
        lines, batches = bench_locked(free, T, k, value, args.single)
        for line in lines:
            print(line)
        for line in bench_eaik(free, T, k, value, args.single, batches):
            print(line)
        print(f"{name}, numerical and global nearest (within the joint limits)")
        rng = np.random.default_rng(1)
        lower, upper = np.where(np.isfinite(robot.qlim), robot.qlim, [[-np.pi], [np.pi]])
        near = np.clip(q + rng.normal(0.0, 0.3, q.shape), lower, upper)
        T_free = robot.fk(q)
        for line in bench_numeric(robot, T_free, near, min(args.single, 100)):
            print(line)
        for line in bench_nearest(robot, T_free, near, min(args.single, 100), args.cases):
            print(line)
        if name in SSIK:
            for line in bench_ssik(name, robot, T_free, args.single):
                print(line)
    name, psi, k = ARM_ANGLE
    robot = dhkin.models.get(name)
    free = unlimited(robot)
    q = configurations(robot, args.batch)
    print(f"{name}, arm angle {psi} (joint limits removed); EAIK with q{k} locked at {psi}")
    for line in bench_arm_angle(free, robot.fk(q), psi, args.single):
        print(line)
    q[:, k - 1] = psi
    for line in bench_eaik(free, free.fk(q), k, psi, args.single):
        print(line)
    print(f"{name}, within the joint limits")
    for line in bench_ssik(name, robot, robot.fk(configurations(robot, args.single, seed=2)),
                           args.single):
        print(line)


if __name__ == "__main__":
    main()
