"""Closed-form IK at and near singular poses: a sweep of every closed-form family (issue 19).

For each built-in arm with a closed form, configurations are drawn at random and then
moved onto (or within ε of) one of its singular sets, found from the joint lines of
the arm (:func:`dhkin.ik.structure.chain_of`), not from its DH table:

- ``wrist``: axes 4 and 6 (UR: axis 6 and axes 2–4) line up, q5 = q5* + ε;
- ``elbow``: the elbow fully stretched or folded, q3 = q3* + ε;
- ``shoulder``: the wrist centre on axis 1, or, with a shoulder offset, at the
  offset's distance from it (left = right), q2 = q2* + ε;
- ``shoulder+wrist``: both at once.

Each pose is solved in one batch with ``q_near`` set to its generating q (limits
off) and the table counts, per family, set and ε:

- ``empty``: poses with no solution (all are reachable: they come from fk);
- ``unflagged``: poses not flagged ``singular`` whose Jacobian at q is rank-deficient
  (``numpy.linalg.matrix_rank`` with its default tolerance);
- ``dup``: poses not flagged ``singular`` holding two solutions within 1e-6 rad;
- ``miss``: poses whose solutions do not include q (modulo 2π, to 1e-6 rad or, where
  the Jacobian at q is ill-conditioned, to 1e-15 times its condition number: the pose
  fixes q no better);
- ``worst``: the largest pose error (m + rad) of any solution.

The targets of issue 19: 0 empty, 0 unflagged, 0 dup and a worst error below 1e-9.
A subset is also solved one pose per call (``--single``), which takes the compiled
single-pose path where numba is installed.

Usage: ``python benchmarks/ik_singular.py [--n 1000] [--single 50] [--seed 0]``
(``DHKIN_NUMBA=0`` for the NumPy path).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import dhkin
from dhkin.ik import closed_form
from dhkin.ik.polish import pose_distance
from dhkin.ik.subproblems import rotate, rotation_to

EPSILONS = (1e-7, 1e-10, 1e-13, 0.0)
MODELS = ("puma560", "irb140", "kr5", "articulated", "stanford", "spherical_arm",
          "cylindrical_wrist", "ur3", "ur5", "ur10", "scara", "cobra600", "planar_elbow")


def move(chain, joints, q, x):
    """The point x (3,) carried by joints ``joints`` (0-based, in order) at values q (N, n)."""
    x = np.broadcast_to(np.asarray(x, dtype=float), (q.shape[0], 3))
    for j in reversed(joints):
        h, p = chain.axes[j], chain.points[j]
        x = p + rotate(h, q[:, j], x - p) if chain.kinds[j] == "R" else x + q[:, j, None] * h
    return x


def sinusoid_samples(f, q, joint):
    """(A, B, C) of f(q_joint) = A cos + B sin + C, from three samples."""
    values = []
    for angle in (0.0, 0.5 * np.pi, np.pi):
        trial = q.copy()
        trial[:, joint] = angle
        values.append(f(trial))
    f0, f90, f180 = values
    C = 0.5 * (f0 + f180)
    return f0 - C, f90 - C, C


def wrist_set(plan, q, rng):
    chain = plan.chain
    h4, h5, h6 = chain.axes[3:6]
    reference = chain.axes[1] if plan.family == "three-parallel" else h4
    q5 = float(rotation_to(h5, h6, reference))
    q = q.copy()
    q[:, 4] = q5 + np.pi * rng.integers(0, 2, len(q))
    return q, 4


def elbow_set(plan, q, rng):
    chain = plan.chain
    if plan.family == "planar":
        revolute = [i for i, kind in enumerate(chain.kinds) if kind == "R"]
        first, joint = revolute[0], revolute[1]
        later = [j for j in range(joint, chain.n) if chain.kinds[j] == "R"]
        point = chain.points[later[1]] if len(later) > 1 else plan.point
    else:
        first, joint = 1, 2
        point = chain.points[3] if plan.family == "three-parallel" else plan.point
    if chain.kinds[joint] != "R":
        return None, joint
    base = chain.points[first]

    def f(trial):
        moved = move(chain, [joint], trial, point)
        return np.sum((moved - base) ** 2, axis=-1)

    A, B, _ = sinusoid_samples(f, q, joint)
    q = q.copy()
    q[:, joint] = np.arctan2(B, A) + np.pi * rng.integers(0, 2, len(q))
    return q, joint


def shoulder_set(plan, q, rng):
    chain = plan.chain
    if plan.family == "planar" or chain.kinds[1] != "R":
        return None, 1
    h1, h2 = chain.axes[:2]
    u = np.cross(h1, h2)
    u /= np.linalg.norm(u)
    p1 = chain.points[0]
    if plan.family == "three-parallel":
        joints, point = [1, 2, 3], plan.point
    else:
        joints, point = [1, 2], plan.point

    def f(trial):
        return (move(chain, joints, trial, point) - p1) @ u

    q = q.copy()
    q[:, 0] = 0.0
    A, B, C = sinusoid_samples(f, q, 1)
    r = np.hypot(A, B)
    ok = np.abs(C) <= r
    q[:, 1] = np.arctan2(B, A) + np.where(rng.integers(0, 2, len(q)) == 1, 1, -1) * np.arccos(
        np.clip(-C / np.maximum(r, 1e-300), -1, 1))
    q[:, 0] = rng.uniform(-np.pi, np.pi, len(q))
    return q[ok], 1


def singular_sets(plan, q, rng):
    sets = {}
    if plan.family in ("spherical-wrist", "three-parallel"):
        sets["wrist"] = wrist_set(plan, q, rng)
    sets["elbow"] = elbow_set(plan, q, rng)
    sets["shoulder"] = shoulder_set(plan, q, rng)
    if "wrist" in sets and sets["shoulder"][0] is not None:
        both, _ = shoulder_set(plan, q, rng)
        both_q, _ = wrist_set(plan, both, rng)
        sets["shoulder+wrist"] = (both_q, 4)
    return {name: value for name, value in sets.items() if value[0] is not None and len(value[0])}


def angle_gap(robot, a, b):
    revolute = np.array([kind == "R" for kind in robot.kinds])
    d = a - b
    return np.where(revolute, np.abs(np.angle(np.exp(1j * d))), np.abs(d))


def measure(robot, Q, single):
    Ts = robot.fk(Q)
    result = robot.ik(Ts, q_near=Q, limits=False)
    J = robot.jacobian(Q)
    deficient = np.linalg.matrix_rank(J) < min(robot.n, 6)
    sigma = np.linalg.svd(J, compute_uv=False)
    # q is fixed by the pose only to rounding times the condition number of J
    recoverable = np.maximum(1e-6, 1e-15 * sigma[:, 0] / np.maximum(sigma[:, -1], 1e-300))
    flagged = np.asarray(result.singular)
    count = np.asarray(result.count)
    q = result.q
    valid = result.valid
    worst = 0.0
    if valid.any():
        rows = np.nonzero(valid)
        worst = float(np.max(pose_distance(robot.fk(q[rows]), Ts[rows[0]])))
    m = q.shape[1]
    gaps = angle_gap(robot, q[:, :, None, :], q[:, None, :, :]).max(axis=-1)
    pair = valid[:, :, None] & valid[:, None, :] & ~np.eye(m, dtype=bool)
    dup = np.any(pair & (gaps < 1e-6), axis=(1, 2)) & ~flagged
    to_q = angle_gap(robot, q, Q[:, None, :]).max(axis=-1)
    miss = ~np.any(valid & (to_q < recoverable[:, None]), axis=1)
    single_bad = 0
    for k in range(min(single, len(Q))):
        one = robot.ik(Ts[k], q_near=Q[k], limits=False)
        errors = [float(pose_distance(robot.fk(x), Ts[k])) for x in one.q]
        if len(one) == 0 or max(errors) > 1e-9 or (deficient[k] and not one.singular):
            single_bad += 1
    return dict(poses=len(Q), empty=int(np.sum(count == 0)),
                unflagged=int(np.sum(deficient & ~flagged)), dup=int(np.sum(dup)),
                miss=int(np.sum(miss)), worst=worst, single_bad=single_bad)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=1000, help="poses per set and ε")
    parser.add_argument("--single", type=int, default=50, help="of those, solved one per call")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--models", nargs="*", default=MODELS)
    args = parser.parse_args()
    rng = np.random.default_rng(args.seed)
    header = (f"{'arm':<18}{'set':<16}{'ε':>8}{'poses':>7}{'empty':>7}{'unflag':>7}{'dup':>5}"
              f"{'miss':>6}{'single':>7}{'worst':>10}")
    print(header)
    print("-" * len(header))
    totals = dict(empty=0, unflagged=0, dup=0, single_bad=0, worst=0.0, poses=0)
    start = time.perf_counter()
    for name in args.models:
        robot = dhkin.models.get(name)
        plan = closed_form(robot)
        low = np.where(np.isfinite(robot.qlim[0]), robot.qlim[0], -np.pi)
        high = np.where(np.isfinite(robot.qlim[1]), robot.qlim[1], np.pi)
        q0 = rng.uniform(low, high, (args.n, robot.n))
        for set_name, (Q, joint) in singular_sets(plan, q0, rng).items():
            for epsilon in EPSILONS:
                moved = Q.copy()
                moved[:, joint] += epsilon * rng.choice([-1.0, 1.0], len(Q))
                row = measure(robot, moved, args.single)
                for key in ("empty", "unflagged", "dup", "single_bad", "poses"):
                    totals[key] += row[key]
                totals["worst"] = max(totals["worst"], row["worst"])
                print(f"{name:<18}{set_name:<16}{epsilon:>8.0e}{row['poses']:>7}{row['empty']:>7}"
                      f"{row['unflagged']:>7}{row['dup']:>5}{row['miss']:>6}{row['single_bad']:>7}"
                      f"{row['worst']:>10.1e}")
    print("-" * len(header))
    print(f"{totals['poses']} poses in {time.perf_counter() - start:.1f} s: {totals['empty']} empty, "
          f"{totals['unflagged']} unflagged rank-deficient, {totals['dup']} unflagged duplicates, "
          f"{totals['single_bad']} bad single calls, worst error {totals['worst']:.1e}")


if __name__ == "__main__":
    main()
