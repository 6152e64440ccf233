"""FK and Jacobian through the array API (dhkin.xp, issue 21): NumPy, PyTorch, JAX, GPUs.

For the PUMA 560 and the UR5, at batches of 10^3 ... 10^6 configurations (10^7 with
``--batches``), times ``Robot.fk`` and ``Robot.jacobian`` on

- NumPy (dhkin's compiled path, as ``robot.fk(ndarray)`` takes it today),
- PyTorch CPU tensors (eager, and ``torch.compile`` where ``--compile`` asks for it),
- JAX CPU arrays under ``jax.jit``,
- pytorch_kinematics (FK, Jacobian) built from the same arm (``robot.to_urdf()``), same
  dtype and batch,
- PyTorch CUDA, JAX GPU and CuPy rows where a GPU is present ("no GPU" otherwise),

and the closed-form IK with every solution (``ik``: ``Robot.ik`` on NumPy, the compiled
path that packs the solutions; :func:`dhkin.xp.ik` on the other libraries, every branch with
masks) beside jaik's UR5 (``jaik.make_robot("ur5")``, its own frames, ``jax.vmap`` under
``jax.jit``) where jaik is installed, and prints the time per call, poses per second and the
ratio to pytorch_kinematics (FK, Jacobian), with the largest deviation of each result from
NumPy's (for ``ik``: of the solutions from the NumPy reference, ``dhkin.xp.ik`` on NumPy).

Run:  python benchmarks/array_api.py                        (float64, 10^3 ... 10^6)
      python benchmarks/array_api.py --batches 100000 --compile
      python benchmarks/array_api.py --dtype float32 --batches 1000 10000000
10^7 configurations take 1.3 GB per float64 pose array and several more for the temporaries
of every library; it is left out of the default run for that reason (and for the seconds that
pytorch_kinematics takes there on a CPU).

Measured 2026-12-18 on the shared 2-core CPU development machine (load ~7, so every figure
is noisy by a factor of up to 3; ratios are of back-to-back runs), float64: PUMA 560 FK at
batch 100,000, torch eager 67-200 ms against pytorch_kinematics 4,400 ms (22x or more);
``torch.compile`` does not help on this CPU (133 ms against 67 ms eager: the finiteness check
of ``q`` breaks the graph). No GPU was available; the GPU rows are untested.

Closed-form IK (``ik`` rows, every branch; ``--batches 1000 10000 --no-peer``, same machine
and load): PUMA 560 at 10,000 poses, NumPy compiled ``Robot.ik`` 321 ms, torch eager 115 ms,
jax jit 102 ms; UR5 at 10,000, 105 ms, 179 ms and 188 ms. Largest deviation from the NumPy
reference 7e-13 (PUMA) and 2e-10 (UR5, torch: a near-singular pose among 10,000, where a
different rounding of the same formula is amplified: ε/σ_min(J) there is 1.4e-9, and both
reproduce the pose to 1e-15). jaik 0.0.3 installed, but its first-use sympy code generation
for the UR5 on JAX (``jaik.make_robot("ur5")``) did not finish within 400 s, nor, tried
again on 2026-12-18 in the background under ``timeout 1800`` at load ~7, within 1800 s (it
was still in its FK common-subexpression pass): no jaik figures.
"""

from __future__ import annotations

import argparse
import re
import time
from collections.abc import Callable
from typing import Any

import numpy as np

import dhkin
from dhkin import xp as backend

DEFAULT_BATCHES = (1_000, 10_000, 100_000, 1_000_000)
ROBOTS = ("puma560", "ur5")


def best_time(function: Callable[[], Any], sync: Callable[[Any], Any], repeat: int) -> float:
    """Best wall time of one call over ``repeat`` calls after a warm-up [s]."""
    sync(function())
    best = np.inf
    for _ in range(repeat):
        start = time.perf_counter()
        sync(function())
        best = min(best, time.perf_counter() - start)
    return best


def repeats(batch: int) -> int:
    """Fewer repetitions for larger batches (the best of them is reported)."""
    return max(2, min(20, 2_000_000 // batch))


class Row:
    """One implementation: a name, how to make its input from NumPy, its fk and jacobian."""

    def __init__(self, name: str, to_input: Callable[[np.ndarray], Any],
                 fk: Callable[[Any], Any] | None, jacobian: Callable[[Any], Any] | None,
                 to_numpy: Callable[[Any], np.ndarray], sync: Callable[[Any], Any],
                 ik: Callable[[Any], Any] | None = None) -> None:
        self.name, self.to_input, self.to_numpy, self.sync = name, to_input, to_numpy, sync
        self.functions = {"fk": fk, "jacobian": jacobian, "ik": ik}


def numpy_rows(robot: dhkin.Robot) -> list[Row]:
    return [Row("numpy (dhkin compiled path)", lambda q: q, robot.fk, robot.jacobian,
                np.asarray, lambda out: out, ik=robot.ik)]


def torch_rows(robot: dhkin.Robot, dtype: str, compile_: bool, notes: list[str]) -> list[Row]:
    try:
        import torch
    except ImportError:
        notes.append("torch not installed: no PyTorch rows")
        return []
    torch_dtype = getattr(torch, dtype)
    rows = []
    devices = ["cpu"] + (["cuda"] if torch.cuda.is_available() else [])
    if not torch.cuda.is_available():
        notes.append("torch cuda: no GPU")
    for device in devices:
        def make(q: np.ndarray, device: str = device) -> Any:
            return torch.asarray(q, dtype=torch_dtype, device=device)

        def sync(out: Any, device: str = device) -> Any:
            if device == "cuda":
                torch.cuda.synchronize()
            return out

        rows.append(Row(f"torch {device} eager", make, robot.fk, robot.jacobian,
                        lambda out: out.cpu().numpy(), sync,
                        ik=lambda T: backend.ik(robot, T).q))
        if compile_:
            fk = torch.compile(lambda q: backend.fk(robot, q))
            jacobian = torch.compile(lambda q: backend.jacobian(robot, q))
            rows.append(Row(f"torch {device} torch.compile", make, fk, jacobian,
                            lambda out: out.cpu().numpy(), sync))
    return rows


def jax_rows(robot: dhkin.Robot, dtype: str, notes: list[str]) -> list[Row]:
    try:
        import jax
    except ImportError:
        notes.append("jax not installed: no JAX rows")
        return []
    jax.config.update("jax_enable_x64", True)
    import jax.numpy as jnp

    rows = []
    fk, jacobian = jax.jit(robot.fk), jax.jit(robot.jacobian)
    ik = jax.jit(lambda T: backend.ik(robot, T).q)
    platforms = ["cpu"]
    try:
        if jax.devices("gpu"):
            platforms.append("gpu")
    except RuntimeError:
        notes.append("jax gpu: no GPU")
    for platform in platforms:
        device = jax.devices(platform)[0]

        def make(q: np.ndarray, device: Any = device) -> Any:
            return jax.device_put(jnp.asarray(q, dtype=dtype), device)

        rows.append(Row(f"jax {platform} jit", make, fk, jacobian, np.asarray,
                        lambda out: out.block_until_ready(), ik=ik))
    return rows


def cupy_rows(robot: dhkin.Robot, dtype: str, notes: list[str]) -> list[Row]:
    try:
        import cupy
        if cupy.cuda.runtime.getDeviceCount() == 0:
            raise RuntimeError
    except Exception:
        notes.append("cupy: not installed or no GPU")
        return []

    def sync(out: Any) -> Any:
        cupy.cuda.Stream.null.synchronize()
        return out

    return [Row("cupy gpu", lambda q: cupy.asarray(q, dtype=dtype), robot.fk, robot.jacobian,
                cupy.asnumpy, sync, ik=lambda T: backend.ik(robot, T).q)]


def jaik_rows(name: str, dtype: str, notes: list[str]) -> list[Row]:
    """jaik's closed-form IK of a UR arm (all 8 branches), on poses of its own FK (its frames
    are not dhkin's: the pose is made from the same joint values by jaik's fk)."""
    if not name.startswith("ur"):
        return []
    try:
        import jaik
        import jax
    except ImportError:
        notes.append("jaik not installed (pip install jaik): no jaik rows")
        return []
    jax.config.update("jax_enable_x64", True)
    import jax.numpy as jnp

    fk, ik_full, _ = jaik.make_robot(name)
    poses = jax.jit(jax.vmap(fk))
    solve = jax.jit(jax.vmap(ik_full))

    def make(q: np.ndarray) -> Any:  # joint values -> jaik's (R, p) of them
        return poses(jnp.asarray(q, dtype=dtype))

    return [Row("jaik cpu jit (its own frames)", make, None, None, np.asarray,
                lambda out: jax.block_until_ready(out), ik=lambda Rp: solve(*Rp)[0])]


def pytorch_kinematics_rows(robot: dhkin.Robot, dtype: str, notes: list[str]) -> list[Row]:
    try:
        import pytorch_kinematics as pk
        import torch
    except ImportError:
        notes.append("pytorch_kinematics not installed (pip install pytorch-kinematics)")
        return []
    urdf = robot.to_urdf()
    tip = "tool" if '<link name="tool"' in urdf else re.findall(r'<link name="([^"]+)"', urdf)[-1]
    torch_dtype = getattr(torch, dtype)
    chain = pk.build_serial_chain_from_urdf(urdf.encode(), tip).to(dtype=torch_dtype)

    def make(q: np.ndarray) -> Any:
        return torch.asarray(q, dtype=torch_dtype)

    return [Row("pytorch_kinematics cpu", make,
                lambda q: chain.forward_kinematics(q).get_matrix(), chain.jacobian,
                lambda out: out.cpu().numpy(), lambda out: out)]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--batches", type=int, nargs="+", default=list(DEFAULT_BATCHES))
    parser.add_argument("--dtype", choices=("float64", "float32"), default="float64")
    parser.add_argument("--robots", nargs="+", default=list(ROBOTS))
    parser.add_argument("--compile", action="store_true",
                        help="add torch.compile rows (compiling takes tens of seconds)")
    parser.add_argument("--no-peer", action="store_true", help="leave pytorch_kinematics out")
    args = parser.parse_args()

    notes: list[str] = []
    print(f"dtype {args.dtype}; best wall time of one call; ratio = pytorch_kinematics time / "
          "this time; dev = max |result - NumPy float64|")
    header = (f"{'robot':8} {'op':8} {'batch':>9} {'implementation':32} {'time [ms]':>10} "
              f"{'poses/s':>10} {'ratio':>7} {'dev':>8}")
    for name in args.robots:
        robot = dhkin.models.get(name)
        rows = (numpy_rows(robot) + torch_rows(robot, args.dtype, args.compile, notes)
                + jax_rows(robot, args.dtype, notes) + cupy_rows(robot, args.dtype, notes))
        peer = [] if args.no_peer else pytorch_kinematics_rows(robot, args.dtype, notes)
        others = [] if args.no_peer else jaik_rows(name, args.dtype, notes)
        print("\n" + header)
        for op in ("fk", "jacobian", "ik"):
            for batch in args.batches:
                q = np.random.default_rng(batch).uniform(-np.pi, np.pi, (batch, robot.n))
                if args.dtype == "float32":
                    q = q.astype(np.float32)
                if op == "ik":  # the poses of q; NumPy's reference has every branch
                    expected = backend.ik(robot, robot.fk(q.astype(np.float64))).q
                else:
                    expected = getattr(robot, op)(q.astype(np.float64))
                times: dict[str, float] = {}
                lines = []
                for row in peer + rows + (others if op == "ik" else []):
                    function = row.functions[op]
                    if function is None:
                        continue
                    given = row.to_input(q)
                    if op == "ik" and row not in others:
                        given = row.to_input(robot.fk(q.astype(np.float64)).astype(q.dtype))
                    try:
                        seconds = best_time(lambda f=function, x=given: f(x), row.sync,
                                            repeats(batch))
                    except (MemoryError, RuntimeError) as error:
                        lines.append((row.name, None, f"failed: {type(error).__name__}"))
                        continue
                    times[row.name] = seconds
                    if op == "ik" and (row in others or row is rows[0]):
                        deviation = float("nan")  # packed (NumPy) or other frames (jaik)
                    else:
                        deviation = float(np.nanmax(np.abs(
                            row.to_numpy(function(given)) - expected)))
                    lines.append((row.name, seconds, deviation))
                reference = times.get(peer[0].name) if peer else None
                for row_name, seconds, deviation in lines:
                    if seconds is None:
                        print(f"{name:8} {op:8} {batch:>9} {row_name:32} {deviation}")
                        continue
                    ratio = f"{reference / seconds:7.1f}" if reference else f"{'-':>7}"
                    print(f"{name:8} {op:8} {batch:>9} {row_name:32} {seconds * 1e3:10.3f} "
                          f"{batch / seconds:10.3g} {ratio} {deviation:8.1e}")
                del expected
    for note in dict.fromkeys(notes):
        print("note:", note)


if __name__ == "__main__":
    main()
