"""Tests of dhkin.compilation: compiling the kernels ahead, use by use (issue 15)."""

from __future__ import annotations

import numpy as np
import pytest

import dhkin
from dhkin import DHKinError, _kernels, compilation


def test_every_use_of_the_size_rule_can_be_compiled():
    """The uses that compile() builds are exactly the families of the size rule."""
    assert set(compilation.USES) == set(_kernels.USES)
    assert dhkin.compile is compilation.compile


def test_unknown_use_and_disabled_numba_are_refused(monkeypatch):
    """An unknown use names the known ones; DHKIN_NUMBA=0 says how to compile."""
    with pytest.raises(DHKinError, match="'fk'"):
        compilation.compile(["fast"])
    monkeypatch.setenv("DHKIN_NUMBA", "0")
    with pytest.raises(DHKinError, match="DHKIN_NUMBA=0"):
        compilation.compile(["fk"])


def test_missing_numba_names_the_extra(monkeypatch):
    """Without numba, compile() raises ImportError naming dhkin[fast]."""
    monkeypatch.delenv("DHKIN_NUMBA", raising=False)
    monkeypatch.setattr(_kernels, "numba_installed", lambda: False)
    with pytest.raises(ImportError, match=r"dhkin\[fast\]"):
        compilation.compile(["fk"])


def test_compiled_closed_form_runs_for_one_pose_afterwards():
    """After compile(["closed-form"]) one pose takes the compiled kernels, with the NumPy
    path's solutions."""
    pytest.importorskip("numba")
    started = []
    seconds = compilation.compile(["closed-form"], on_start=lambda use, label: started.append(use))
    assert started == ["closed-form"]
    assert seconds["closed-form"] >= 0.0
    assert _kernels.ready("closed-form")
    assert _kernels.ready("fk")
    robot = dhkin.models.puma560()
    T = robot.fk(np.array([0.1, 0.3, -0.2, 0.4, 0.5, 0.6]))
    compiled = robot.ik(T)
    from dhkin.ik import _run_numpy, closed_form

    packed, _ = _run_numpy(robot, closed_form.plan_of(robot), T[None], None, True)
    expected = packed.q[0][packed.valid[0]]
    np.testing.assert_allclose(np.sort(compiled.q, axis=0), np.sort(expected, axis=0),
                               atol=1e-9)
