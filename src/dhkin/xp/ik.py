r"""Every closed-form IK solution on any array library: PyTorch, JAX, CuPy (issue 21).

:func:`ik` runs the NumPy reference of the closed forms
(:func:`dhkin.ik.closed_form.reference.candidates`: the subproblems of
:mod:`dhkin.ik.subproblems`, the decoupling of §4.2 and the families of
:mod:`dhkin.ik.position` and :mod:`dhkin.ik.parallel`) on the target poses' own array
library, so that the solutions are arrays of that library, on its device and in its float
dtype, and ``torch.autograd`` and ``jax.grad`` differentiate them with respect to the pose.
It returns every branch of every pose in a fixed order, with masks instead of a packed
list:

- ``q`` (..., m, n): the joint values of each branch, revolute angles wrapped into
  (-π, π] (moved by one turn into the limits where that lands inside, as
  :meth:`Robot.ik <dhkin.Robot.ik>` does), NaN where the branch is not a solution;
- ``valid`` (..., m): a real root that reproduces the pose (to
  :data:`dhkin.ik.closed_form.assemble.ACCEPT_TOL`) and, with ``limits=True``, lies within
  the joint limits;
- ``branches`` (..., m, k): the branch labels, True where label j takes its second name
  in ``names[j]`` (``("left", "right")``, ``("elbow-down", "elbow-up")``, ...).

Unlike :meth:`Robot.ik <dhkin.Robot.ik>` it neither merges the branches that coincide at a
singular pose, nor polishes rounding-damaged candidates by Newton steps, nor writes reasons
(the sentences of the NumPy path, which need Python strings per pose): those stay on NumPy.
No Python loop runs over the poses and nothing is read back from the arrays (no branch on
the data), so ``jax.jit`` and ``torch.compile`` trace it.

Examples
--------
>>> import array_api_strict as xp
>>> import dhkin
>>> robot = dhkin.models.puma560()
>>> T = robot.fk(xp.asarray([0.1, -0.4, 0.3, 0.2, 0.5, -0.6]))
>>> found = dhkin.xp.ik(robot, T)
>>> found.q.shape, found.valid.shape, found.names[-1]
((8, 6), (8,), ('no-flip', 'flip'))
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np

from dhkin.errors import DHKinError

if TYPE_CHECKING:
    from dhkin.robot import Robot

__all__ = ["Solutions", "ik"]


class Solutions(NamedTuple):
    """Every closed-form branch of poses ``(...)``, arrays of the poses' library."""

    q: Any
    """(..., m, n) joint values [rad or m]; NaN where ``valid`` is False."""
    valid: Any
    """(..., m) bool: a solution of the pose (within the limits, with ``limits=True``)."""
    branches: Any
    """(..., m, k) bool: label j takes ``names[j][1]`` where True, else ``names[j][0]``."""
    names: tuple[tuple[str, str], ...]
    """``(when_false, when_true)`` of each label, in the order of ``branches``' last axis."""


def ik(robot: Robot, T: Any, q_near: Any = None, *, limits: bool = True) -> Solutions:
    r"""Every closed-form solution of :math:`\mathrm{fk}(q) = T` (4.2), in ``T``'s library.

    Parameters
    ----------
    robot : Robot
        A robot with a closed form (:func:`dhkin.ik.plan` says which).
    T : (..., 4, 4) array
        Target poses (world), an array of any array-API library (NumPy too, which gives
        NumPy arrays); float32 or float64 (integers become float64).
    q_near : (..., n) array, optional
        The value of a joint that the pose leaves free (a singular pose: the wrist
        centre on axis 1, a singular wrist); 0 without it.
    limits : bool
        Mark the branches outside the joint limits as not valid.

    Returns
    -------
    Solutions
        ``q``, ``valid``, ``branches``, ``names`` (see the module docstring), in the
        branch order of the NumPy reference.

    Raises
    ------
    NoClosedFormError
        If the robot has no closed form.
    DHKinError
        If ``T`` is not of shape (..., 4, 4), not real, or (where its values can be read:
        not inside ``jax.jit``) not finite.
    """
    from dhkin import xp as backend
    from dhkin.ik.closed_form import plan_of
    from dhkin.ik.closed_form.assemble import ACCEPT_TOL
    from dhkin.ik.closed_form.reference import candidates
    from dhkin.ik.polish import pose_distance
    from dhkin.ik.result import LIMIT_TOL, wrap_into_limits
    from dhkin.ik.subproblems import constant, namespace

    plan = plan_of(robot)
    xp = namespace(T)
    T = _poses(xp, T)
    lead, n = tuple(T.shape[:-2]), robot.n
    T = xp.reshape(T, (-1, 4, 4))
    N = T.shape[0]
    if q_near is None:
        q_ref = xp.zeros((N, n), dtype=T.dtype) if xp is np else xp.zeros(
            (N, n), dtype=T.dtype, device=_where(T))
    else:
        q_ref = xp.reshape(xp.broadcast_to(_near(xp, q_near, T, n), (*lead, n)), (N, n))
    found = candidates(plan, T, q_ref)
    m = found.q.shape[1]
    q = wrap_into_limits(robot, found.q)
    valid = found.valid & xp.all(xp.isfinite(q), axis=-1)
    q = xp.where(valid[..., None], q, 0.0)  # a NaN candidate would poison fk and gradients
    error = pose_distance(backend.fk(robot, q) if xp is not np else robot.fk(q), T[:, None, ...])
    # float32 reproduces a pose only to its own rounding (ACCEPT_TOL is float64's)
    valid = valid & (error <= max(ACCEPT_TOL, 1e3 * _epsilon(xp, T.dtype)))
    if limits:
        lower, upper = (constant(xp, limit, T) for limit in robot.qlim)
        inside = (q >= lower - LIMIT_TOL) & (q <= upper + LIMIT_TOL)
        valid = valid & xp.all(inside, axis=-1)
    q = xp.where(valid[..., None], q, float("nan"))
    labels = [xp.broadcast_to(label.mask, (N, m)) for label in found.labels]
    branches = (xp.stack(labels, axis=-1) if labels
                else xp.zeros((N, m, 0), dtype=xp.bool) if xp is np
                else xp.zeros((N, m, 0), dtype=xp.bool, device=_where(T)))
    return Solutions(xp.reshape(q, (*lead, m, n)), xp.reshape(valid, (*lead, m)),
                     xp.reshape(branches, (*lead, m, branches.shape[-1])), found.label_names())


def _where(T: Any) -> Any:
    """The device of an array of another library than NumPy (a tracer's too)."""
    from dhkin.xp import _compat

    return _compat().device(T)


def _epsilon(xp: Any, dtype: Any) -> float:
    """The machine epsilon of a float dtype of ``xp``."""
    return float(np.finfo(dtype).eps) if xp is np else float(xp.finfo(dtype).eps)


def _poses(xp: Any, T: Any) -> Any:
    """``T`` checked: shape (..., 4, 4), real (integers become float64), finite where its
    values can be read."""
    if xp is np:
        T = np.asarray(T)
    if T.ndim < 2 or tuple(T.shape[-2:]) != (4, 4):
        raise DHKinError(f"`T` must have shape (..., 4, 4), got {tuple(T.shape)}.")
    if xp.isdtype(T.dtype, "integral"):
        T = xp.astype(T, xp.float64)
    elif not xp.isdtype(T.dtype, "real floating"):
        raise DHKinError(f"`T` must hold real numbers, got dtype {T.dtype}.")
    if xp is not np:
        from dhkin.xp import _check_finite, _compat

        _check_finite(_compat(), xp, xp.reshape(T, (*T.shape[:-2], 16)), "T", "entry")
    elif not np.all(np.isfinite(T)):
        raise DHKinError("`T` must be finite, got a NaN or infinite entry.")
    return T


def _near(xp: Any, q_near: Any, T: Any, n: int) -> Any:
    """``q_near`` as an array of T's library, dtype and device, shape (..., n)."""
    if xp is np:
        near = np.asarray(q_near, dtype=T.dtype)
    else:
        from dhkin.xp import _compat

        near = xp.asarray(q_near, dtype=T.dtype, device=_compat().device(T))
    if near.ndim == 0 or near.shape[-1] != n:
        raise DHKinError(
            f"`q_near` must have shape (..., {n}) for a {n}-joint robot, got {tuple(near.shape)}."
        )
    return near
