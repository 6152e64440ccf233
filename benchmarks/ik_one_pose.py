"""Where the time of one ``robot.ik(T)`` of a compiled closed form goes (issue 20, item 3).

Times each layer of the call on its own, from the outside in — ``Robot.ik``, the one-pose
path (``dhkin.ik.closed_form.solve_one``) and its kernel, and the general path
(``dhkin.ik.solve``, ``closed_form.solve``, ``compiled.run``) — as CPU time per call
(``time.process_time``, best of several repeats: the machine may be shared), each beside
its ratio to EAIK's PUMA 560 call measured in the same run. A layer's own cost is its
time minus the next one's. Run on a tree without the one-pose path
(``PYTHONPATH=/tmp/base/src``) it times the general path only.

Usage: ``python benchmarks/ik_one_pose.py [--calls 3000] [--arm puma560]``
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

import dhkin
from dhkin.ik import closed_form
from dhkin.ik.closed_form import compiled
from dhkin.ik.result import IKResult
from dhkin.tolerances import POSE_TOL
from ik import eaik_robot, poses, unlimited  # benchmarks/ik.py


def per_call(run, calls: int, repeat: int = 7) -> float:
    """Best CPU time of one ``run()`` [µs] over ``repeat`` loops of ``calls`` calls."""
    best = float("inf")
    for _ in range(repeat):
        start = time.process_time()
        for _ in range(calls):
            run()
        best = min(best, (time.process_time() - start) / calls)
    return best * 1e6


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--calls", type=int, default=3000)
    parser.add_argument("--arm", default="puma560")
    args = parser.parse_args()
    dhkin.compile(["closed-form"])
    puma = unlimited(dhkin.models.puma560())
    _, T_puma = poses(puma, 1)
    solver, M = eaik_robot(puma)
    T_eaik = T_puma[0].copy()
    T_eaik[:3, :3] = T_puma[0, :3, :3] @ M[:3, :3].T
    robot = unlimited(dhkin.models.get(args.arm))
    q, T = poses(robot, 1)
    T, q_near = T[0], q[0]
    plan = closed_form.plan_of(robot)
    robot.ik(T)
    fast = closed_form.compiled_plan(robot, plan)
    rows = [("EAIK IK(T), PUMA 560 (C++)", lambda: solver.IK(T_eaik)),
            ("robot.ik(T)", lambda: robot.ik(T)),
            ("robot.ik(T, q_near)", lambda: robot.ik(T, q_near))]
    one = getattr(closed_form, "solve_one", None)
    if one is not None:
        entry = closed_form._ONE[id(robot)]
        kernel, near, out = compiled._compiled[2], np.zeros(6), np.empty(compiled.ONE_SIZE)
        status = kernel(entry.one, T, near, False, True, out)
        m = status & 15
        done = out.copy()
        done.setflags(write=False)
        labels, inside = entry.label(status), closed_form._INSIDE_BY_COUNT[m]
        rows += [("  closed_form.solve_one", lambda: one(robot, T, None, True)),
                 ("  its kernel (compiled._solve_one)",
                  lambda: kernel(entry.one, T, near, False, True, out)),
                 ("  its buffer (np.empty)", lambda: np.empty(compiled.ONE_SIZE)),
                 ("  its result (views, IKResult)", lambda: IKResult._of(
                     done[:6 * m].reshape(m, 6), labels, entry.method, done[48:48 + m], inside,
                     robot._revolute))]
    T1 = T[None]
    outputs = (np.empty((1, 8, 6)), np.empty((1, 8), dtype=np.int64), np.empty((1, 8)),
               np.empty((1, 8), dtype=bool), np.zeros(1, dtype=np.int64), np.zeros(1, dtype=bool),
               np.zeros(1, dtype=bool))  # ... counts, delicate, singular
    rows += [("general: dhkin.ik.solve", lambda: dhkin.ik.solve(robot, T)),
             ("  closed_form.solve", lambda: closed_form.solve(robot, plan, T, None, True, True,
                                                              pose_tol=POSE_TOL)),
             ("  compiled.run (7 output arrays)",
              lambda: compiled.run(*fast, T1, None, True, True)),
             ("  its kernel (compiled._solve_range)",
              lambda: compiled._compiled[1](fast.code, fast.constants, T1, compiled._NO_NEAR,
                                            False, True, *outputs, 0, 1, fast.packed_chain,
                                            True))]
    times = [(label, per_call(run, args.calls)) for label, run in rows]
    eaik = min(times[0][1], per_call(rows[0][1], args.calls))
    print(f"{args.arm}, {dhkin.__file__}; load average {os.getloadavg()[0]:.2f} "
          f"on {os.cpu_count()} CPUs")
    print(f"{'':40s} {'us/call':>8s} {'x EAIK':>8s}")
    for label, t in times:
        print(f"  {label:<38s} {t:>8.2f} {t / eaik:>7.2f}x")


if __name__ == "__main__":
    main()
