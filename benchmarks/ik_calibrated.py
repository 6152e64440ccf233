"""Calibrated arms (issue 14, point 2): the nominal closed form carried by Newton, vs the general 6R.

For a UR10, a PUMA 560 and a KUKA KR 16 (no joint limits), every DH constant a, α, d, θ
is perturbed by a normal amount (σ 0.5 mm / 1 mrad by default), so that no exact closed
form applies. Random joint values give the poses. Prints, per arm:

- the nominal (unperturbed) arm's closed form, µs per pose in one batch call and for one
  pose per call (median of ``--single`` calls);
- the calibrated arm through ``robot.ik`` (``dhkin.ik.calibrated``), the same two figures,
  and their ratios to the nominal arm's;
- the general 6R (``dhkin.ik.general6r``) on the calibrated arm, µs per pose batched;
- how many poses the calibrated path handed to the general 6R, and the poses whose
  solution set differs from the general 6R's (modulo 2π, 1e-6 rad), split into those the
  calibrated path answered itself and those the general 6R answered (on the subset);
- poses whose generating q was not found;
- with ``--why``, after the table: why the handed poses were handed on
  (``dhkin.ik.calibrated.handed_on``, a pose counted under each check it failed), and
  how many of them the general 6R gave more solutions than the nominal arm's carried
  ones (those really needed it).

With ``--cpu`` every time is CPU time (``time.process_time``, all threads of this process:
the machine may be shared), batches the best of ``benchmarks/ik.py``'s REPEAT runs. The
first line gives EAIK's PUMA 560 call per pose, the yardstick of ``benchmarks/ik.py``,
measured in the same run (``benchmarks/ik.py``'s ``measure_yardstick``).

Run:
    python benchmarks/ik_calibrated.py [--poses 10000] [--single 200] [--mm 0.5] [--mrad 1] [--why]
                                       [--cpu]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import dhkin
from dhkin.ik import calibrated, general6r
from ik import YARDSTICK, best_time, measure_yardstick  # benchmarks/ik.py

KR16 = [(0.26, -np.pi / 2, 0.675, 0.0), (0.68, 0.0, 0.0, 0.0), (0.035, np.pi / 2, 0.0, 0.0),
        (0.0, -np.pi / 2, -0.67, 0.0), (0.0, np.pi / 2, 0.0, 0.0), (0.0, np.pi, -0.158, 0.0)]
SAME_TOL = 1e-6


def unlimited(robot: dhkin.Robot) -> dhkin.Robot:
    return robot.replace(joints=tuple(
        type(joint)(**{**{f: getattr(joint, f) for f in joint.__slots__}, "qlim": None})
        for joint in robot.joints))


def perturb(robot: dhkin.Robot, rng: np.random.Generator, length: float,
            angle: float) -> dhkin.Robot:
    joints = []
    for joint in robot.joints:
        fields = {f: getattr(joint, f) for f in joint.__slots__}
        fields["a"] += rng.normal() * length
        fields["alpha"] += rng.normal() * angle
        fields["offset"] += rng.normal() * angle
        fields["d"] += rng.normal() * length
        joints.append(type(joint)(**fields))
    return robot.replace(joints=tuple(joints))


def gap(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.abs(np.angle(np.exp(1j * (a[:, None, :] - b[None, :, :])))).max(axis=-1)


def same(a: np.ndarray, b: np.ndarray) -> bool:
    if len(a) != len(b):
        return False
    return len(a) == 0 or bool(gap(a, b).min(axis=1).max() < SAME_TOL
                               and gap(b, a).min(axis=1).max() < SAME_TOL)


CLOCK = [time.perf_counter]
"""The clock of every time: the wall clock, or ``time.process_time`` with ``--cpu``."""


def batched(robot: dhkin.Robot, T: np.ndarray) -> tuple[float, object]:
    robot.ik(T[:600])  # compile / cache, the parallel batch kernel (> 256 poses) included
    if CLOCK[0] is time.process_time:
        elapsed, result = best_time(lambda: robot.ik(T), len(T), time.process_time)
        return elapsed * 1e6, result
    start = time.perf_counter()
    result = robot.ik(T)
    return (time.perf_counter() - start) / len(T) * 1e6, result


def single(robot: dhkin.Robot, T: np.ndarray, count: int) -> float:
    robot.ik(T[0])
    clock = CLOCK[0]
    times = []
    for k in range(min(count, len(T))):
        start = clock()
        robot.ik(T[k])
        times.append(clock() - start)
    return float(np.median(times)) * 1e6


def carried_counts(robot: dhkin.Robot, T: np.ndarray, why: np.ndarray) -> np.ndarray:
    """Distinct converged solutions of the nominal arm's carried rows, per pose."""
    setup = calibrated._setup(robot)
    cand, valid, _, delicate = calibrated._raw(setup, T, None)
    x, error, _, _ = calibrated._carry(robot, setup, T, cand, valid, delicate)
    good = valid & (error < general6r.ACCEPT_TOL * setup.size)
    counts = np.zeros(len(T), dtype=int)
    for k in np.flatnonzero(why):
        rows = x[k][good[k]]
        if len(rows):
            close = gap(rows, rows) < SAME_TOL
            counts[k] = len({int(np.argmax(row)) for row in close})
    return counts


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--poses", type=int, default=10_000)
    parser.add_argument("--single", type=int, default=200)
    parser.add_argument("--mm", type=float, default=0.5)
    parser.add_argument("--mrad", type=float, default=1.0)
    parser.add_argument("--seed", type=int, default=14)
    parser.add_argument("--why", action="store_true", help="why poses were handed on")
    parser.add_argument("--cpu", action="store_true", help="CPU time (time.process_time)")
    args = parser.parse_args()
    if args.cpu:
        CLOCK[0] = time.process_time
    dhkin.compile(["closed-form", "general-6r", "numeric"])  # steady state: compiled kernels at every size (issue 15's rule
    # would keep small calls on NumPy in a fresh process)
    rng = np.random.default_rng(args.seed)
    arms = {"UR10": unlimited(dhkin.models.ur10()), "PUMA 560": unlimited(dhkin.models.puma560()),
            "KR 16": dhkin.Robot.from_table(KR16, name="kr16")}
    measure_yardstick(args.single)
    print(f"{args.poses} poses per arm, perturbation σ {args.mm} mm / {args.mrad} mrad; "
          f"{'CPU ' if args.cpu else ''}times in µs per pose; EAIK's PUMA 560 call (yardstick): "
          + (f"{min(YARDSTICK):.2f} µs" if YARDSTICK else "not installed"))
    header = ("arm", "nominal batch", "nominal 1", "calib. batch", "calib. 1", "ratio batch",
              "ratio 1", "6R batch", "to 6R", "differ (own)", "differ (6R)", "q missed")
    print(" | ".join(header))
    reasons = []
    for name, nominal in arms.items():
        robot = perturb(nominal, rng, args.mm * 1e-3, args.mrad * 1e-3)
        q = rng.uniform(-np.pi, np.pi, (args.poses, 6))
        T = robot.fk(q)
        T_nominal = nominal.fk(q)
        nominal_batch, _ = batched(nominal, T_nominal)
        nominal_one = single(nominal, T_nominal, args.single)
        calibrated_batch, result = batched(robot, T)
        calibrated_one = single(robot, T, args.single)
        general6r.solve(robot, T[:4])
        start = CLOCK[0]()
        general = general6r.solve(robot, T)
        general_batch = (CLOCK[0]() - start) / len(T) * 1e6
        handed = own = theirs = missed = 0
        why = calibrated.handed_on(robot, T)
        for k in range(len(T)):
            mine = result[k].q  # type: ignore[index]
            by_6r = any(label[0].startswith("root ")
                        for label in result.branches[k])  # type: ignore[attr-defined]
            handed += by_6r
            if not same(mine, general[k].q):
                if by_6r:
                    theirs += 1
                else:
                    own += 1
            if len(mine) == 0 or gap(mine, q[k:k + 1]).min() >= SAME_TOL:
                missed += 1
        reasons.append((name, why, general.count, carried_counts(robot, T, why)))
        row = (name, f"{nominal_batch:.1f}", f"{nominal_one:.1f}", f"{calibrated_batch:.1f}",
               f"{calibrated_one:.1f}", f"{calibrated_batch / nominal_batch:.1f}",
               f"{calibrated_one / nominal_one:.1f}", f"{general_batch:.1f}", str(handed),
               str(own), str(theirs), str(missed))
        print(" | ".join(row), flush=True)
    if args.why:
        print("\nwhy the poses were handed on (a pose under each check it failed); "
              "'needed': the general 6R has more solutions than were carried")
        for name, why, general_count, carried in reasons:
            handed = why != 0
            print(f"{name}: {int(handed.sum())} handed, "
                  f"{int((handed & (general_count > carried)).sum())} needed")
            for bit, text in enumerate(calibrated.WHY):
                hit = (why >> bit) & 1 == 1
                alone = why == 1 << bit
                if hit.any():
                    print(f"  {text}: {int(hit.sum())} ({int(alone.sum())} for this alone), "
                          f"needed {int((hit & (general_count > carried)).sum())}")


if __name__ == "__main__":
    main()
