"""A robot file nobody here wrote against the built-in model of the same arm (issue 14).

rtb-data's ``puma560_robot.urdf`` writes π/2 as ``1.570796325`` (1.8e-9 off; its
wrist centre splits by 1e-10 m along axis 5): its structure holds within the
structure tolerance but not exactly, and dhkin solves the arm as it is in closed form
(a tilted wrist, the split closed from θ6), with no Newton refinement. This prints,
for it and for ``dhkin.models.puma560()``:
the solver (``dhkin.ik.plan``), time per pose one pose per call and in one batched
call, solutions per pose and the worst pose error (position [m] + angle [rad]) of
every solution, and the ratio of the URDF's time to the model's (target: 1.2 at
most). Joint limits are off (``limits=False``): the two files limit the joints
differently, and poses without a solution inside the limits cost the explanation of
why. Times are the best of three runs, with the compiled kernels made first
(``dhkin.compile()``, where numba is installed): otherwise the first robot measured
runs NumPy until the size rule of ``DHKIN_NUMBA`` unset decides to compile.

Usage: ``python benchmarks/urdf_ik.py [--single 2000] [--batch 20000]``
(needs ``rtb-data``: ``pip install ".[compare]"``).
"""

from __future__ import annotations

import argparse
import contextlib
import time
from pathlib import Path

import numpy as np

import dhkin
from dhkin.ik.polish import pose_distance

REPEAT = 3


def best(run, count: int) -> float:
    """Best time per item [µs] of ``run()`` over ``REPEAT`` runs of ``count`` items."""
    times = []
    for _ in range(REPEAT):
        start = time.perf_counter()
        run()
        times.append(time.perf_counter() - start)
    return min(times) / count * 1e6


def measure(robot: dhkin.Robot, single: int, batch: int) -> tuple[float, float, float, float]:
    rng = np.random.default_rng(0)
    q = rng.uniform(-1.5, 1.5, size=(max(single, batch), robot.n))
    T = robot.fk(q)
    robot.ik(T[0])  # compile and cache the structure
    one = best(lambda: [robot.ik(T[k], limits=False) for k in range(single)], single)
    many = best(lambda: robot.ik(T[:batch], limits=False), batch)
    result = robot.ik(T[:batch], limits=False)
    rows = np.nonzero(result.valid)
    error = float(np.max(pose_distance(robot.fk(result.q[rows]), T[:batch][rows[0]])))
    return one, many, float(result.count.mean()), error


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--single", type=int, default=2000)
    parser.add_argument("--batch", type=int, default=20000)
    args = parser.parse_args()
    import rtbdata

    with contextlib.suppress(ImportError):  # no numba: both robots run NumPy
        dhkin.compile()

    path = (Path(rtbdata.__file__).parent / "xacro" / "unimation_puma560_description" / "urdf"
            / "puma560_robot.urdf")
    robots = {"rtb-data puma560_robot.urdf": dhkin.from_urdf(path),
              "dhkin.models.puma560()": dhkin.models.puma560()}
    print(f"{'robot':30} {'one pose [µs]':>14} {'batch [µs/pose]':>16} {'sol/pose':>9} "
          f"{'worst error':>12}  solver")
    figures = {}
    for label, robot in robots.items():
        figures[label] = one, many, count, error = measure(robot, args.single, args.batch)
        print(f"{label:30} {one:14.1f} {many:16.2f} {count:9.2f} {error:12.2g}  "
              f"{dhkin.ik.plan(robot).method}")
    urdf, model = figures.values()
    print(f"ratio URDF / model: one pose {urdf[0] / model[0]:.2f}, batch {urdf[1] / model[1]:.2f}")


if __name__ == "__main__":
    main()
