"""The iiwa's closed form at a chosen arm angle beside the PUMA's closed form (issue 18).

For the KUKA LBR iiwa 14 (``robot.ik(T, arm_angle=psi)``, :mod:`dhkin.ik.srs`) and the
PUMA 560 (``robot.ik(T)``), with joint limits off (``limits=False``: every solution),
this prints per pose: one pose per call, one call for a batch of N poses, solutions
per pose and the worst error (largest |fk(q) - T| entry over every returned
solution). For the iiwa also the exact feasible intervals of ψ of one pose
(:func:`dhkin.ik.srs.arm_angle_intervals`) and the self-motion on the default grid
(``robot.ik_family``). Times are the best of three runs, on one machine in one run.
Beside each time is its ratio to EAIK's PUMA 560 call per pose (``benchmarks/ik.py``'s
yardstick, measured in the same run at the start and at the end, the faster taken),
so that figures from different machines (or a loaded one) compare; without EAIK
the column is empty.

Usage: ``python benchmarks/ik_srs.py [--batch 10000] [--single 1000] [--cpu] [--threads N]``
(``--threads 1``: the batches on one of numba's threads, whose CPU time ``--cpu`` then
measures without the other threads' waiting)
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

import dhkin
from dhkin.ik.srs import arm_angle, arm_angle_intervals
from ik import YARDSTICK  # benchmarks/ik.py's yardstick
from ik import best_time as best_of_runs
from ik import measure_yardstick as ik_measure_yardstick


def poses(robot: dhkin.Robot, count: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    lower, upper = robot.qlim
    q = rng.uniform(np.maximum(lower, -np.pi), np.minimum(upper, np.pi), size=(count, robot.n))
    return q, robot.fk(q)


def worst(robot: dhkin.Robot, q: np.ndarray, T: np.ndarray) -> float:
    return float(np.max(np.abs(robot.fk(q) - T))) if len(q) else float("nan")


CPU = [False]
"""``--cpu``: time by ``time.process_time`` (the CPU time of every thread of this process)
instead of the wall clock, for a machine shared with other work."""


def best_time(run, count: int) -> tuple[float, object]:
    """Best time per item of ``run()`` over benchmarks/ik.py's REPEAT runs (wall clock, or
    CPU with ``--cpu``), and the last result."""
    return best_of_runs(run, count, time.process_time if CPU[0] else time.perf_counter)


def measure_yardstick(single: int) -> None:
    """EAIK's PUMA 560 call per pose (benchmarks/ik.py's ``measure_yardstick``, by this
    script's clock), into ``YARDSTICK``."""
    ik_measure_yardstick(single, time.process_time if CPU[0] else time.perf_counter, YARDSTICK)


LINES: list[tuple[str, float, float, float]] = []
"""(label, µs per pose, solutions per pose, worst error) of each row, printed at the end,
when the yardstick has been measured twice."""


def row(label: str, us: float, solutions: float, error: float) -> None:
    LINES.append((label, us, solutions, error))


def section(title: str) -> None:
    LINES.append((title, float("nan"), float("nan"), float("nan")))


def table() -> str:
    head = f"{'':46s} {'µs/pose':>10s} {'/EAIK':>9s} {'sol/pose':>10s} {'worst err':>12s}"
    lines = [head]
    for label, us, solutions, error in LINES:
        if np.isnan(us):
            lines.append(label)
            continue
        ratio = f"{us / min(YARDSTICK):>8.2f}x" if YARDSTICK else f"{'':>9s}"
        lines.append(f"  {label:<44s} {us:>10.2f} {ratio} {solutions:>10.2f} {error:>12.1e}")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--batch", type=int, default=10_000)
    parser.add_argument("--single", type=int, default=1_000)
    parser.add_argument("--cpu", action="store_true",
                        help="time by CPU time (process_time), not the wall clock")
    parser.add_argument("--threads", type=int, default=0,
                        help="numba threads for the batches (default: numba's)")
    args = parser.parse_args()
    CPU[0] = args.cpu
    if args.threads:
        import numba

        numba.set_num_threads(args.threads)
    print(f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} CPUs; "
          f"{'CPU time' if args.cpu else 'wall clock'}, best of runs"
          + (f"; {args.threads} numba thread(s)" if args.threads else ""))
    dhkin.compile(["closed-form"])  # steady state: compiled kernels at every size (issue 15's rule
    # would keep small calls on NumPy in a fresh process)
    measure_yardstick(args.single)

    puma = dhkin.models.puma560()
    _, T = poses(puma, args.batch)
    puma.ik(T[0], limits=False)
    puma.ik(T[:300], limits=False)  # compile
    single, found = best_time(lambda: [puma.ik(t, limits=False) for t in T[:args.single]],
                              args.single)
    q = np.concatenate([r.q for r in found])
    counts = [len(r) for r in found]
    section("PUMA 560, robot.ik(T)")
    row("one pose per call", single * 1e6, float(np.mean(counts)),
        worst(puma, q, np.repeat(T[:args.single], counts, axis=0)))
    batched, result = best_time(lambda: puma.ik(T, limits=False), args.batch)
    row(f"batch of {args.batch}", batched * 1e6, float(np.mean(result.count)),
        worst(puma, result.q[result.valid], T[np.nonzero(result.valid)[0]]))

    iiwa = dhkin.models.iiwa14()
    q_true, T = poses(iiwa, args.batch, seed=1)
    psi = arm_angle(iiwa, q_true)
    iiwa.ik(T[0], arm_angle=psi[0], limits=False)
    iiwa.ik(T[:300], arm_angle=psi[:300], limits=False)  # compile
    single, found = best_time(
        lambda: [iiwa.ik(t, arm_angle=p, limits=False) for t, p in zip(T[:args.single],
                                                                       psi[:args.single])],
        args.single)
    q = np.concatenate([r.q for r in found])
    counts = [len(r) for r in found]
    section("KUKA iiwa 14, robot.ik(T, arm_angle=psi)")
    row("one pose per call", single * 1e6, float(np.mean(counts)),
        worst(iiwa, q, np.repeat(T[:args.single], counts, axis=0)))
    batched, result = best_time(lambda: iiwa.ik(T, arm_angle=psi, limits=False), args.batch)
    row(f"batch of {args.batch}", batched * 1e6, float(np.mean(result.count)),
        worst(iiwa, result.q[result.valid], T[np.nonzero(result.valid)[0]]))
    few = min(args.single, 100)
    intervals, _ = best_time(lambda: [arm_angle_intervals(iiwa, t) for t in T[:few]], few)
    row("feasible intervals of ψ (one pose)", intervals * 1e6, float("nan"), float("nan"))
    family, fam = best_time(lambda: [iiwa.ik_family(t) for t in T[:few]], few)
    row("ik_family, 361 + ends arm angles (one pose)", family * 1e6, 8.0,
        max(float(np.nanmax(f.error)) for f in fam))
    measure_yardstick(args.single)
    if YARDSTICK:
        print(f"yardstick: EAIK's PUMA 560 call, one pose per call: {min(YARDSTICK):.2f} µs "
              f"(start {YARDSTICK[0]:.2f}, end {YARDSTICK[-1]:.2f})")
    else:
        print("yardstick: EAIK is not installed (pip install '.[compare]'): no ratios")
    print(table())


if __name__ == "__main__":
    main()
