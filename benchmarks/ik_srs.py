"""The iiwa's closed form at a chosen arm angle beside the PUMA's closed form (issue 18).

For the KUKA LBR iiwa 14 (``robot.ik(T, arm_angle=psi)``, :mod:`dhkin.ik.srs`) and the
PUMA 560 (``robot.ik(T)``), with joint limits off (``limits=False``: every solution),
this prints per pose: one pose per call, one call for a batch of N poses, solutions
per pose and the worst error (largest |fk(q) - T| entry over every returned
solution). For the iiwa also the exact feasible intervals of ψ of one pose
(:func:`dhkin.ik.srs.arm_angle_intervals`) and the self-motion on the default grid
(``robot.ik_family``). Times are the best of three runs, on one machine in one run.

Usage: ``python benchmarks/ik_srs.py [--batch 10000] [--single 1000]``
"""

from __future__ import annotations

import argparse

import numpy as np

import dhkin
from dhkin.ik.srs import arm_angle, arm_angle_intervals
from ik import best_time  # benchmarks/ik.py's timing: best of its REPEAT runs


def poses(robot: dhkin.Robot, count: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    lower, upper = robot.qlim
    q = rng.uniform(np.maximum(lower, -np.pi), np.minimum(upper, np.pi), size=(count, robot.n))
    return q, robot.fk(q)


def worst(robot: dhkin.Robot, q: np.ndarray, T: np.ndarray) -> float:
    return float(np.max(np.abs(robot.fk(q) - T))) if len(q) else float("nan")


def row(label: str, us: float, solutions: float, error: float) -> str:
    return f"  {label:<44s} {us:>10.2f} {solutions:>10.2f} {error:>12.1e}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--batch", type=int, default=10_000)
    parser.add_argument("--single", type=int, default=1_000)
    args = parser.parse_args()
    dhkin.compile(["closed-form"])  # steady state: compiled kernels at every size (issue 15's rule
    # would keep small calls on NumPy in a fresh process)
    print(f"{'':46s} {'µs/pose':>10s} {'sol/pose':>10s} {'worst err':>12s}")

    puma = dhkin.models.puma560()
    _, T = poses(puma, args.batch)
    puma.ik(T[0], limits=False)
    puma.ik(T[:300], limits=False)  # compile
    single, found = best_time(lambda: [puma.ik(t, limits=False) for t in T[:args.single]],
                              args.single)
    q = np.concatenate([r.q for r in found])
    counts = [len(r) for r in found]
    print("PUMA 560, robot.ik(T)")
    print(row("one pose per call", single * 1e6, float(np.mean(counts)),
              worst(puma, q, np.repeat(T[:args.single], counts, axis=0))))
    batched, result = best_time(lambda: puma.ik(T, limits=False), args.batch)
    print(row(f"batch of {args.batch}", batched * 1e6, float(np.mean(result.count)),
              worst(puma, result.q[result.valid], T[np.nonzero(result.valid)[0]])))

    iiwa = dhkin.models.iiwa14()
    q_true, T = poses(iiwa, args.batch, seed=1)
    psi = arm_angle(iiwa, q_true)
    iiwa.ik(T[0], arm_angle=psi[0], limits=False)
    single, found = best_time(
        lambda: [iiwa.ik(t, arm_angle=p, limits=False) for t, p in zip(T[:args.single],
                                                                       psi[:args.single])],
        args.single)
    q = np.concatenate([r.q for r in found])
    counts = [len(r) for r in found]
    print("KUKA iiwa 14, robot.ik(T, arm_angle=psi)")
    print(row("one pose per call", single * 1e6, float(np.mean(counts)),
              worst(iiwa, q, np.repeat(T[:args.single], counts, axis=0))))
    batched, result = best_time(lambda: iiwa.ik(T, arm_angle=psi, limits=False), args.batch)
    print(row(f"batch of {args.batch}", batched * 1e6, float(np.mean(result.count)),
              worst(iiwa, result.q[result.valid], T[np.nonzero(result.valid)[0]])))
    few = min(args.single, 100)
    intervals, _ = best_time(lambda: [arm_angle_intervals(iiwa, t) for t in T[:few]], few)
    print(row("feasible intervals of ψ (one pose)", intervals * 1e6, float("nan"), float("nan")))
    family, fam = best_time(lambda: [iiwa.ik_family(t) for t in T[:few]], few)
    print(row("ik_family, 361 + ends arm angles (one pose)", family * 1e6, 8.0,
              max(float(np.nanmax(f.error)) for f in fam)))


if __name__ == "__main__":
    main()
