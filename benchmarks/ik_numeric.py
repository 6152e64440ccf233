"""Numerical IK on arms without a closed form: dhkin beside roboticstoolbox-python, Pinocchio, ikpy.

For the Franka Panda (modified DH), the KUKA LBR iiwa 14 and the Kinova Jaco (a 6R arm
without a spherical wrist), 200 random configurations drawn uniformly inside the joint
limits (seeded) give 200 reachable targets ``fk(q)``. Each solver starts from nothing
(random restarts of its own) and must return, for each target, one configuration with

    position error < 1e-6 m,  orientation error < 1e-6 rad,  inside the joint limits,

all three checked here with dhkin's fk (every other library is built from the same DH
table, and its fk is checked against dhkin's first). Printed: success rate, mean time per
target (wall clock, best of --repeat runs for dhkin's numba kernel and rtb; one call per
target, and one batched call for all targets where the library has one), and mean
iterations per target (all restarts included; dhkin's count is that of the batched call).

Solvers:
- dhkin ``robot.ik(Ts, method="numeric", tol=1e-6)``: batched, and one target per call;
  numba kernel where numba is installed, and the NumPy kernel.
- roboticstoolbox-python's C++ ``ets().ik_LM(T, tol=5e-13)`` (E = ½ eᵀe < 5e-13, that is
  |e| < 1e-6, the same strict tolerance), joint_limits=True, its default 100 searches; the
  ETS is L_0 Rz(q1) L_1 ... Rz(qn) L_n from dhkin's table (ik_LM takes no joint offsets, so
  the Jaco's sit in the constants L_i), unlimited joints limited to ±π for its restarts.
- Pinocchio: the damped CLIK loop of its documentation (inverse-kinematics example,
  DT = 0.1, damping 1e-12, 1000 iterations, |log6| < 1e-6), with up to 10 random restarts
  inside the limits and q clipped into them: a Python loop over Pinocchio's C++ kinematics.
- ikpy: ``chain.inverse_kinematics_frame(T, orientation_mode="all")`` (SciPy least squares),
  with up to 10 random restarts, on fewer targets (it is slow).

Run with the reference libraries installed (``pip install ".[compare]"``, and ikpy):
    python benchmarks/ik_numeric.py [--targets 200] [--robots panda iiwa14 jaco]
"""

from __future__ import annotations

import argparse
import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

import dhkin
from dhkin import models
from dhkin.ik import numeric
from dhkin.transforms import rot_x, rot_z, trans_x, trans_z

POSITION_TOL = 1e-6  # m
ORIENTATION_TOL = 1e-6  # rad
RESTARTS_OTHERS = 10


@dataclass
class Row:
    """One line of the table."""

    solver: str
    mode: str
    targets: int
    success: float
    time_per_target: float  # s
    iterations: float  # mean per target, NaN where unknown


def random_configurations(robot: dhkin.Robot, count: int, seed: int) -> np.ndarray:
    """Configurations uniform inside the limits (±π where unlimited), (count, n)."""
    low, high = robot.qlim
    low = np.where(np.isfinite(low), low, -np.pi)
    high = np.where(np.isfinite(high), high, np.pi)
    return np.random.default_rng(seed).uniform(low, high, size=(count, robot.n))


def success(robot: dhkin.Robot, q: np.ndarray, T: np.ndarray) -> np.ndarray:
    """Strict success per target: position < 1e-6 m, rotation angle < 1e-6 rad, inside limits."""
    ok = np.all(np.isfinite(q), axis=-1)
    q = np.where(ok[:, None], q, 0.0)
    F = robot.fk(q)
    position = np.linalg.norm(F[:, :3, 3] - T[:, :3, 3], axis=-1)
    M = T[:, :3, :3] @ np.swapaxes(F[:, :3, :3], -1, -2)
    skew = np.stack([M[:, 2, 1] - M[:, 1, 2], M[:, 0, 2] - M[:, 2, 0], M[:, 1, 0] - M[:, 0, 1]], -1)
    angle = np.arctan2(np.linalg.norm(skew, axis=-1) / 2, (np.trace(M, axis1=1, axis2=2) - 1) / 2)
    inside = np.all((q >= robot.qlim[0] - 1e-12) & (q <= robot.qlim[1] + 1e-12), axis=-1)
    return ok & (position < POSITION_TOL) & (angle < ORIENTATION_TOL) & inside


def timed(function: Callable[[], object]) -> tuple[object, float]:
    start = time.perf_counter()
    value = function()
    return value, time.perf_counter() - start


# --------------------------------------------------------------------------- dhkin


def dhkin_rows(robot: dhkin.Robot, T: np.ndarray, single_count: int, repeat: int) -> list[Row]:
    rows = []
    kernels = ["numba", "numpy"] if numeric.compiled.kernel() is not None else ["numpy"]
    for kernel in kernels:
        numeric.solve(robot, T[:2], tol=POSITION_TOL, kernel=kernel)  # compile, warm caches
        iterations = dhkin_iterations(robot, T, kernel)
        best = np.inf
        for _ in range(repeat if kernel == "numba" else 1):
            batch, elapsed = timed(lambda kernel=kernel: robot.ik(
                T, method="numeric", tol=POSITION_TOL, kernel=kernel))
            best = min(best, elapsed)
        q = np.where(batch.valid[:, :1], batch.q[:, 0], np.nan)  # type: ignore[attr-defined]
        rows.append(Row(f"dhkin ({kernel})", "batched", len(T),
                        success(robot, q, T).mean(), best / len(T), iterations))
        count = single_count if kernel == "numba" else min(single_count, 50)
        best = np.inf
        for _ in range(repeat if kernel == "numba" else 1):
            solutions = np.full((count, robot.n), np.nan)
            start = time.perf_counter()
            for k in range(count):
                result = robot.ik(T[k], method="numeric", tol=POSITION_TOL, kernel=kernel)
                if len(result):
                    solutions[k] = result.q[0]
            best = min(best, time.perf_counter() - start)
        rows.append(Row(f"dhkin ({kernel})", "one per call", count,
                        success(robot, solutions, T[:count]).mean(), best / count, np.nan))
    return rows


def dhkin_iterations(robot: dhkin.Robot, T: np.ndarray, kernel: str) -> float:
    """Mean LM steps per target, restarts included (from the solver's internal outcome)."""
    options = numeric._Options.parse(POSITION_TOL, None, numeric.DEFAULT_ITERATIONS,
                                     numeric.DEFAULT_RESTARTS, 1, numeric.DEFAULT_DISTINCT,
                                     0, kernel)
    outcome = numeric._run(robot, T, None, True, options)
    return float(outcome.iterations.mean())


# --------------------------------------------------------------------------- shared model


def joint_placements(robot: dhkin.Robot) -> list[np.ndarray]:
    """Fixed transforms L_0..L_n with fk(q) = L_0 Rz(q1) L_1 ... Rz(qn) L_n (revolute chains)."""
    table = robot.table
    n = robot.n
    if robot.convention is dhkin.Convention.MODIFIED:
        def head(i: int) -> np.ndarray:
            a, alpha, _, theta = table[i]
            return rot_x(alpha) @ trans_x(a) @ rot_z(theta)

        L = [robot.base @ head(0)]
        L += [trans_z(table[i, 2]) @ head(i + 1) for i in range(n - 1)]
        L.append(trans_z(table[n - 1, 2]) @ robot.tool)
    else:
        def tail(i: int) -> np.ndarray:
            a, alpha, d, _ = table[i]
            return trans_z(d) @ trans_x(a) @ rot_x(alpha)

        L = [robot.base @ rot_z(table[0, 3])]
        L += [tail(i) @ rot_z(table[i + 1, 3]) for i in range(n - 1)]
        L.append(tail(n - 1) @ robot.tool)
    q = random_configurations(robot, 1, 99)[0]
    T = L[0]
    for i in range(n):
        T = T @ rot_z(q[i]) @ L[i + 1]
    assert np.allclose(T, robot.fk(q), atol=1e-12), "joint placements disagree with fk"
    return L


def random_starts(robot: dhkin.Robot, count: int, seed: int) -> np.ndarray:
    return random_configurations(robot, count, seed)


# --------------------------------------------------------------------------- rtb


def rtb_rows(robot: dhkin.Robot, T: np.ndarray, repeat: int) -> list[Row]:
    try:
        import roboticstoolbox as rtb
    except ImportError:
        return []
    # the chain as an ETS, L_0 Rz(q1) L_1 ... Rz(qn) L_n (the C++ ik_LM takes no joint offsets,
    # so they sit in the constant transforms); unlimited joints get ±π for rtb's restarts
    L = joint_placements(robot)
    low, high = robot.qlim
    low = np.where(np.isfinite(low), low, -np.pi)
    high = np.where(np.isfinite(high), high, np.pi)
    elements = [rtb.ET.SE3(L[0])]
    for i in range(robot.n):
        elements += [rtb.ET.Rz(qlim=[low[i], high[i]]), rtb.ET.SE3(L[i + 1])]
    ets = rtb.ETS(elements)
    q = random_configurations(robot, 1, 5)[0]
    assert np.allclose(ets.eval(q), robot.fk(q), atol=1e-12), "rtb fk disagrees"
    ets.ik_LM(T[0], tol=5e-13)
    best = np.inf
    for _ in range(repeat):
        solutions = np.full((len(T), robot.n), np.nan)
        iterations = np.zeros(len(T))
        start = time.perf_counter()
        for k in range(len(T)):
            solution = ets.ik_LM(T[k], tol=5e-13)
            if solution.success:
                solutions[k] = solution.q
            iterations[k] = solution.iterations
        best = min(best, time.perf_counter() - start)
    return [Row("rtb ets().ik_LM (C++)", "one per call", len(T),
                success(robot, solutions, T).mean(), best / len(T), iterations.mean())]


# --------------------------------------------------------------------------- pinocchio


def pinocchio_rows(robot: dhkin.Robot, T: np.ndarray) -> list[Row]:
    try:
        import pinocchio as pin
    except ImportError:
        return []
    L = joint_placements(robot)
    model = pin.Model()
    parent = 0
    for i in range(robot.n):
        parent = model.addJoint(parent, pin.JointModelRZ(), pin.SE3(L[i][:3, :3].copy(),
                                L[i][:3, 3].copy()), f"joint{i + 1}")
    tool = model.addFrame(pin.Frame("tool", parent, 0, pin.SE3(L[-1][:3, :3].copy(),
                                    L[-1][:3, 3].copy()), pin.FrameType.OP_FRAME))
    data = model.createData()
    lower, upper = robot.qlim
    starts = random_starts(robot, len(T) * RESTARTS_OTHERS, 7)
    q_check = starts[0]
    pin.framesForwardKinematics(model, data, q_check)
    assert np.allclose(data.oMf[tool].homogeneous, robot.fk(q_check), atol=1e-12)

    def clik(target: np.ndarray, q: np.ndarray) -> tuple[np.ndarray, bool, int]:
        desired = pin.SE3(target[:3, :3].copy(), target[:3, 3].copy())
        for i in range(1000):
            pin.framesForwardKinematics(model, data, q)
            current = data.oMf[tool]
            error_frame = current.actInv(desired)
            error = pin.log(error_frame).vector
            if np.linalg.norm(error) < 1e-6:
                return q, True, i
            J = pin.computeFrameJacobian(model, data, q, tool, pin.LOCAL)
            J = -pin.Jlog6(error_frame.inverse()) @ J
            v = -J.T @ np.linalg.solve(J @ J.T + 1e-12 * np.eye(6), error)
            q = np.clip(pin.integrate(model, q, v * 0.1), lower, upper)
        return q, False, 1000

    count = min(len(T), 50)
    solutions = np.full((count, robot.n), np.nan)
    iterations = np.zeros(count)
    start = time.perf_counter()
    for k in range(count):
        for r in range(RESTARTS_OTHERS):
            q, ok, steps = clik(T[k], starts[k * RESTARTS_OTHERS + r])
            iterations[k] += steps
            if ok:
                solutions[k] = q
                break
    elapsed = time.perf_counter() - start
    return [Row("Pinocchio (docs CLIK, Python loop)", "one per call", count,
                success(robot, solutions, T[:count]).mean(), elapsed / count, iterations.mean())]


# --------------------------------------------------------------------------- ikpy


def ikpy_rows(robot: dhkin.Robot, T: np.ndarray) -> list[Row]:
    try:
        from ikpy.chain import Chain
        from ikpy.link import OriginLink, URDFLink
    except ImportError:
        return []
    L = joint_placements(robot)

    def rpy(R: np.ndarray) -> np.ndarray:
        """URDF roll-pitch-yaw of R = Rz(yaw) Ry(pitch) Rx(roll)."""
        return np.array([np.arctan2(R[2, 1], R[2, 2]), np.arcsin(-np.clip(R[2, 0], -1, 1)),
                         np.arctan2(R[1, 0], R[0, 0])])

    links = [OriginLink()]
    for i in range(robot.n):
        links.append(URDFLink(f"joint{i + 1}", L[i][:3, 3], rpy(L[i][:3, :3]), rotation=[0, 0, 1],
                              bounds=tuple(robot.qlim[:, i])))
    links.append(URDFLink("tool", L[-1][:3, 3], rpy(L[-1][:3, :3]), joint_type="fixed"))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        chain = Chain(links, active_links_mask=[False] + [True] * robot.n + [False])
    starts = random_starts(robot, len(T) * RESTARTS_OTHERS, 8)

    def full(q: np.ndarray) -> np.ndarray:
        return np.r_[0.0, q, 0.0]

    assert np.allclose(chain.forward_kinematics(full(starts[0])), robot.fk(starts[0]), atol=1e-9)
    count = min(len(T), 20)
    solutions = np.full((count, robot.n), np.nan)
    start = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for k in range(count):
            for r in range(RESTARTS_OTHERS):
                q = chain.inverse_kinematics_frame(T[k], initial_position=full(
                    starts[k * RESTARTS_OTHERS + r]), orientation_mode="all")[1:-1]
                if success(robot, q[None], T[k:k + 1])[0]:
                    solutions[k] = q
                    break
    elapsed = time.perf_counter() - start
    return [Row("ikpy (SciPy least squares)", "one per call", count,
                success(robot, solutions, T[:count]).mean(), elapsed / count, np.nan)]


# --------------------------------------------------------------------------- main


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--targets", type=int, default=200)
    parser.add_argument("--robots", nargs="+", default=["panda", "iiwa14", "jaco"])
    parser.add_argument("--seed", type=int, default=2026)
    parser.add_argument("--repeat", type=int, default=3, help="best of this many timings")
    parser.add_argument("--skip-slow", action="store_true", help="leave out Pinocchio and ikpy")
    arguments = parser.parse_args()
    print(f"{arguments.targets} random reachable targets inside the limits per robot; success = "
          f"position < {POSITION_TOL:g} m, orientation < {ORIENTATION_TOL:g} rad, inside limits\n")
    header = f"{'robot':8} {'solver':36} {'mode':13} {'targets':>7} {'success':>8} " \
             f"{'time/target':>12} {'iterations':>10}"
    print(header)
    print("-" * len(header))
    for name in arguments.robots:
        robot = models.get(name)
        T = robot.fk(random_configurations(robot, arguments.targets, arguments.seed))
        rows = dhkin_rows(robot, T, arguments.targets, arguments.repeat)
        rows += rtb_rows(robot, T, arguments.repeat)
        if not arguments.skip_slow:
            rows += pinocchio_rows(robot, T)
            rows += ikpy_rows(robot, T)
        for row in rows:
            iterations = "" if np.isnan(row.iterations) else f"{row.iterations:.1f}"
            print(f"{name:8} {row.solver:36} {row.mode:13} {row.targets:7d} "
                  f"{100 * row.success:7.1f}% {1e6 * row.time_per_target:9.1f} µs "
                  f"{iterations:>10}")
        print()


if __name__ == "__main__":
    main()
