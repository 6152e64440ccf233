"""Start-up: wall times of a first call, each in a fresh process (issue 15).

Prints one table. Rows: ``import dhkin``; the commands ``dhkin fk``, ``dhkin ik`` and
``dhkin show`` on the PUMA 560; a first ``robot.fk(q)`` and ``robot.ik(T)`` (import
included); a first batch of 100,000 IK poses. Columns: a cold numba cache (an empty
``NUMBA_CACHE_DIR``, as on a new machine), a warm one (after ``dhkin compile``), and
``DHKIN_NUMBA=0`` (NumPy only). Beside them, for scale: ``python -c "import numpy"``,
``import pinocchio`` and ``import roboticstoolbox`` where installed. Each figure is the
best of ``--repeat`` runs [s].

Run:  python benchmarks/startup.py [--repeat 3] [--batch 100000] [--src PATH] [--skip-cold]

``--src`` times another source tree of dhkin (its ``src`` folder), for a before/after
comparison in one run; ``--no-compile`` leaves its cache as it is (otherwise the warm
column first runs ``python -m dhkin compile`` there, untimed).
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

PUMA_Q = "0 0.3 -0.2 0 0.5 0"
FIRST_FK = ("import numpy as np, dhkin; r = dhkin.models.puma560(); "
            "r.fk(np.array([0, 0.3, -0.2, 0, 0.5, 0.0]))")
FIRST_IK = ("import numpy as np, dhkin; r = dhkin.models.puma560(); "
            "r.ik(r.fk(np.array([0, 0.3, -0.2, 0, 0.5, 0.0])))")
BATCH_IK = ("import numpy as np, dhkin; r = dhkin.models.puma560(); "
            "q = np.random.default_rng(0).uniform(-1, 1, ({batch}, 6)); r.ik(r.fk(q))")


def cases(batch: int) -> list[tuple[str, list[str]]]:
    python = [sys.executable]
    return [
        ("import dhkin", [*python, "-c", "import dhkin"]),
        ("dhkin fk puma560", [*python, "-m", "dhkin", "fk", "puma560", "--q", *PUMA_Q.split()]),
        ("dhkin ik puma560", [*python, "-m", "dhkin", "ik", "puma560", "--xyz", "0.5", "0.1",
                              "0.4", "--zyz", "0", "3.14", "0"]),
        ("dhkin show puma560", [*python, "-m", "dhkin", "show", "puma560"]),
        ("first robot.fk(q)", [*python, "-c", FIRST_FK]),
        ("first robot.ik(T)", [*python, "-c", FIRST_IK]),
        (f"first ik batch of {batch:,}", [*python, "-c", BATCH_IK.format(batch=batch)]),
    ]


def wall(command: list[str], env: dict[str, str]) -> float:
    """Wall time of ``command`` [s]; NaN where it fails."""
    start = time.perf_counter()
    done = subprocess.run(command, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                          text=True, check=False)
    elapsed = time.perf_counter() - start
    if done.returncode != 0:
        print(f"  failed ({done.returncode}): {' '.join(command)}: "
              f"{done.stderr.strip().splitlines()[-1:]}", file=sys.stderr)
        return float("nan")
    return elapsed


def best(command: list[str], env: dict[str, str], repeat: int, cold: bool = False) -> float:
    times = []
    for _ in range(repeat):
        if cold:
            with tempfile.TemporaryDirectory(prefix="dhkin-cold-") as empty:
                times.append(wall(command, {**env, "NUMBA_CACHE_DIR": empty}))
        else:
            times.append(wall(command, env))
    return min(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--batch", type=int, default=100_000)
    parser.add_argument("--src", default=str(Path(__file__).resolve().parent.parent / "src"),
                        help="the dhkin source folder to time (default: this tree's src)")
    parser.add_argument("--skip-cold", action="store_true", help="leave out the cold column")
    parser.add_argument("--no-compile", action="store_true",
                        help="do not run 'dhkin compile' before the warm column")
    args = parser.parse_args()

    base = {key: value for key, value in os.environ.items()
            if key not in ("DHKIN_NUMBA", "NUMBA_CACHE_DIR")}
    base["PYTHONPATH"] = args.src
    columns = {"warm": base, "DHKIN_NUMBA=0": {**base, "DHKIN_NUMBA": "0"}}
    if not args.skip_cold:
        columns = {"cold": base, **columns}
    print(f"dhkin from {args.src}; best of {args.repeat} fresh processes [s]")
    if not args.no_compile:
        took = wall([sys.executable, "-m", "dhkin", "compile"], base)
        print(f"(warm cache prepared by 'python -m dhkin compile' in {took:.1f} s)")

    header = f"{'case':32}" + "".join(f"{name:>15}" for name in columns)
    print(header)
    print("-" * len(header))
    for label, command in cases(args.batch):
        cells = [best(command, env, args.repeat, cold=name == "cold")
                 for name, env in columns.items()]
        print(f"{label:32}" + "".join(f"{cell:15.2f}" for cell in cells), flush=True)

    print("\nfor scale (same machine, fresh processes):")
    for label, code in (("python -c 'import numpy'", "import numpy"),
                        ("import pinocchio", "import pinocchio"),
                        ("import roboticstoolbox", "import roboticstoolbox")):
        try:
            seconds = best([sys.executable, "-c", code], base, args.repeat)
        except OSError:
            seconds = float("nan")
        note = "" if seconds == seconds else "  (not installed)"
        print(f"{label:32}{seconds:15.2f}{note}", flush=True)


if __name__ == "__main__":
    main()
