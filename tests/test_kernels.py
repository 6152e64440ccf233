"""Tests of dhkin._kernels: the NumPy and numba chain products agree with each other."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from dhkin import DHKinError, _kernels
from tests.test_robot import random_robot, reference_fk


@pytest.fixture
def numpy_only(monkeypatch):
    """Force the NumPy path, as where numba is missing or DHKIN_NUMBA=0."""
    monkeypatch.setattr(_kernels, "compiled", None)
    monkeypatch.setattr(_kernels, "numba_kernels", lambda: None)


@pytest.mark.parametrize("convention", ["standard", "modified"])
@pytest.mark.parametrize("frames", [True, False])
def test_numpy_path_equals_reference(convention, frames, numpy_only):
    """The NumPy recurrence equals the product of basic transforms (3.5)."""
    rng = np.random.default_rng(10)
    for n in (1, 2, 6, 7):
        robot = random_robot(rng, n, convention, frames=frames)
        q = rng.uniform(-3, 3, (5, n))
        expected = np.array([reference_fk(robot, row) for row in q])
        assert_allclose(robot.fk(q), expected, atol=1e-12)
        assert_allclose(robot.fk(q[0]), expected[0], atol=1e-12)


@pytest.mark.parametrize("convention", ["standard", "modified"])
def test_numba_and_numpy_give_the_same_numbers(convention):
    """Both implementations agree to rounding, for poses and for every frame."""
    if _kernels.numba_kernels() is None:
        pytest.skip("numba is not installed")
    rng = np.random.default_rng(11)
    for n in (1, 3, 6, 7):
        robot = random_robot(rng, n, convention)
        q = rng.uniform(-3, 3, (50, n))
        chain = robot._chain
        assert_allclose(robot.fk(q), _kernels.chain_numpy(q, chain, False), atol=1e-14, rtol=0)
        assert_allclose(robot.fk_all(q), _kernels.chain_numpy(q, chain, True), atol=1e-14, rtol=0)
        assert_allclose(robot.fk(q[3]), _kernels.chain_numpy(q[3:4], chain, False)[0], atol=1e-14)


def test_numpy_path_rejects_non_finite_values(numpy_only):
    """Without numba, NaN in q still raises naming the joint."""
    robot = random_robot(np.random.default_rng(12), 3, "standard")
    with pytest.raises(DHKinError, match="joint 2 must be finite"):
        robot.fk([0.0, np.nan, 0.0])


def test_exact_twists_fold_to_exact_cosines():
    """Twists at multiples of π/2 compile to exact 0 and ±1, others to cos/sin."""
    twists = np.array([0.0, np.pi / 2, -np.pi / 2, np.pi, 0.3])
    assert _kernels._exact_cos(twists).tolist() == [1.0, 0.0, 0.0, -1.0, np.cos(0.3)]
    assert _kernels._exact_sin(twists).tolist() == [0.0, 1.0, -1.0, 0.0, np.sin(0.3)]


def test_parallel_batches_give_the_same_numbers_as_serial(monkeypatch):
    """Batches shared among the cores equal the one-core kernel bit for bit."""
    if _kernels.numba_kernels() is None:
        pytest.skip("numba is not installed")
    rng = np.random.default_rng(13)
    robot = random_robot(rng, 6, "modified")
    q = rng.uniform(-3, 3, (300, 6))
    monkeypatch.setattr(_kernels, "PARALLEL_MIN", 100)
    parallel_poses, parallel_frames = robot.fk(q), robot.fk_all(q)
    monkeypatch.setattr(_kernels, "PARALLEL_MIN", 10**9)
    np.testing.assert_array_equal(parallel_poses, robot.fk(q))
    np.testing.assert_array_equal(parallel_frames, robot.fk_all(q))


# ------------------------------------------------------------ when to compile (issue 15)


@pytest.fixture
def fresh_rule(monkeypatch):
    """The size rule as in a new process: nothing saved, nothing running, numba importable,
    its cache holding every family; DHKIN_NUMBA unset."""
    monkeypatch.delenv("DHKIN_NUMBA", raising=False)
    monkeypatch.setattr(_kernels, "_saved", {})
    monkeypatch.setattr(_kernels, "_ready", set())
    monkeypatch.setattr(_kernels, "numba_installed", lambda: True)
    monkeypatch.setattr(_kernels, "cached", lambda use: True)
    monkeypatch.setattr(_kernels, "sys", type("S", (), {"modules": {}, "version_info": (3, 11)}))


@pytest.mark.parametrize("use", list(_kernels.USES))
def test_one_pose_runs_on_numpy_and_a_large_batch_compiles(use, fresh_rule):
    """Unset DHKIN_NUMBA, one pose is NumPy; a batch whose NumPy time beyond the compiled
    path exceeds START + load compiles (the ski-rental rule of _kernels.wanted)."""
    spec = _kernels.USES[use]
    assert not _kernels.wanted(use, 1)
    cost = _kernels.START + spec.load
    breakeven = int(np.ceil((cost - spec.saved_per_call) / spec.saved_per_pose))
    _kernels._saved.clear()
    assert not _kernels.wanted(use, breakeven // 2)
    _kernels._saved.clear()
    assert _kernels.wanted(use, breakeven + 1)


def test_hot_loop_of_single_calls_switches_after_paying_back(fresh_rule):
    """Calls of one pose switch once their saved time adds up to the cost, and not before."""
    spec = _kernels.USES["closed-form"]
    calls = (_kernels.START + spec.load) / (spec.saved_per_call + spec.saved_per_pose)
    answers = [_kernels.wanted("closed-form", 1) for _ in range(int(calls) + 2)]
    assert not any(answers[: int(calls) - 1])
    assert answers[-1]


def test_cold_cache_needs_a_larger_batch(fresh_rule, monkeypatch):
    """With numba's cache empty the cost is a compilation: a batch that pays a load does not."""
    spec = _kernels.USES["closed-form"]
    warm = int((_kernels.START + spec.load) / spec.saved_per_pose) + 10
    monkeypatch.setattr(_kernels, "cached", lambda use: False)
    assert not _kernels.wanted("closed-form", warm)
    _kernels._saved.clear()
    assert _kernels.wanted("closed-form", int((_kernels.START + spec.compile)
                                              / spec.saved_per_pose) + 10)


def test_environment_forces_either_path(fresh_rule, monkeypatch):
    """DHKIN_NUMBA=0: never compiled; DHKIN_NUMBA=1: always (numba installed), at any size;
    kernels once running serve every size."""
    monkeypatch.setenv("DHKIN_NUMBA", "0")
    assert not _kernels.wanted("fk", 10**9)
    monkeypatch.setenv("DHKIN_NUMBA", "1")
    assert _kernels.wanted("fk", 1)
    monkeypatch.setattr(_kernels, "numba_installed", lambda: False)
    assert not _kernels.wanted("fk", 1)
    monkeypatch.delenv("DHKIN_NUMBA")
    _kernels.acquired("numeric")
    assert _kernels.wanted("numeric", 1)
    assert _kernels.ready("numeric")


def test_cache_probe_follows_numba_cache_dir(tmp_path, monkeypatch):
    """cached() looks where numba keeps NUMBA_CACHE_DIR's entries: empty is cold, an index
    of the probe kernel newer than its source is warm, an older one is stale."""
    import hashlib
    import os
    from pathlib import Path

    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
    assert not _kernels.cached("fk")
    folder = os.path.dirname(os.path.abspath(_kernels.__file__))
    sub = tmp_path / f"{Path(folder).name}_{hashlib.sha1(folder.encode()).hexdigest()}"
    sub.mkdir()
    index = sub / "_kernels._chain_single-999.py{}{}.nbi".format(*__import__("sys").version_info)
    index.write_bytes(b"")
    assert _kernels.cached("fk")
    os.utime(index, (0, 0))
    assert not _kernels.cached("fk")
    assert not _kernels.cached("closed-form")


def test_compiling_is_announced_once(monkeypatch, caplog):
    """A compilation (cold cache) is a WARNING on the 'dhkin' logger, said once per use;
    a load from the cache is INFO; listeners hear both."""
    import logging

    monkeypatch.setattr(_kernels, "_announced", set())
    monkeypatch.setattr(_kernels, "cached", lambda use: use == "fk")
    heard = []
    with caplog.at_level(logging.INFO, logger="dhkin"), _kernels.listening(heard.append):
        _kernels.announce("numeric")
        _kernels.announce("numeric")
        _kernels.announce("fk")
    levels = [(record.levelname, record.getMessage()) for record in caplog.records]
    assert [level for level, _ in levels] == ["WARNING", "INFO"]
    assert "once per machine" in levels[0][1]
    assert "numerical" in levels[0][1]
    assert heard == [message for _, message in levels]
    _kernels.announce("general-6r")
    assert len(heard) == 2  # the listener left with its block


def test_first_calls_of_a_fresh_process_do_not_import_numba():
    """A new process's first fk and ik of one pose (and a small batch) run on NumPy without
    importing numba, and give the answers of the compiled path (issue 15)."""
    import subprocess
    import sys

    code = ("import sys, numpy as np, dhkin; r = dhkin.models.puma560(); "
            "q = np.array([0.1, 0.3, -0.2, 0.4, 0.5, 0.6]); T = r.fk(q); res = r.ik(T); "
            "r.fk(np.zeros((50, 6))); r.ik(r.fk(np.zeros((20, 6)) + 0.1)); "
            "print(len(res) > 0, float(np.abs(r.fk(res.q) - T).max()) < 1e-9, "
            "'numba' in sys.modules)")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          env=fresh_environment(), timeout=120, check=False)
    assert done.returncode == 0, done.stderr
    assert done.stdout.split() == ["True", "True", "False"]


def fresh_environment() -> dict:
    """The environment of a new process that imports this tree's dhkin, DHKIN_NUMBA unset."""
    import os
    from pathlib import Path

    import dhkin

    env = {key: value for key, value in os.environ.items() if key != "DHKIN_NUMBA"}
    env["PYTHONPATH"] = str(Path(dhkin.__file__).resolve().parents[1])
    return env


@pytest.mark.parametrize("use", list(_kernels.USES))
def test_each_use_writes_its_probe_into_the_cache(use):
    """After a use's kernels ran, cached(use) says so: its probe is a kernel that its
    solves compile and numba caches (the general 6R's probe was one no solve calls, so
    every process said "compiling ... about 30 s" while it loaded from the cache)."""
    pytest.importorskip("numba")
    import os

    if os.environ.get("DHKIN_NUMBA") == "0" or os.environ.get("NUMBA_DISABLE_JIT") == "1":
        pytest.skip("the compiled kernels are off")
    import dhkin
    from dhkin import models

    dhkin.compile([use])
    robot = models.get("jaco") if use == "general-6r" else models.puma560()
    q = np.full((3, robot.n), 0.3)
    if use == "fk":
        robot.fk(np.tile(q, (200, 1)))
    elif use == "numeric":
        robot.ik(robot.fk(q[0]), q_near=q[0] + 0.1, method="numeric")
    else:
        robot.ik(robot.fk(q))
    assert _kernels.cached(use)
