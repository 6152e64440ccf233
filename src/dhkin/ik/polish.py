r"""What the solvers share below them: the pose error and the Newton polish.

Every solver ends by measuring how far a configuration's tool pose is from the target
and, where a closed form or an elimination lost digits, by a few Newton steps on that
error. Both live here once, for the closed form (:mod:`dhkin.ik.closed_form`), the
general 6R (:mod:`dhkin.ik.general6r`), the calibrated arms
(:mod:`dhkin.ik.calibrated`), the refinement of closed forms (:mod:`dhkin.ik.refine`),
the redundant and S-R-S solvers and the numerical solver (:mod:`dhkin.ik.numeric`).

Pose error
----------
The error of a pose :math:`T = (R, p)` against a target :math:`(R^*, p^*)`, both in
one frame, is the twist

.. math:: e = [e_p;\ e_R] = \big[p^* - p;\ \log(R^* R^T)^\vee\big]

(:func:`pose_error`, the rotation vector of :func:`dhkin.transforms.rotation_log`);
its size :math:`|e_p| + |e_R|` [m + rad] is :func:`pose_distance`.

Newton polish
-------------
:func:`newton_polish` takes Newton steps :math:`\Delta q = J^T (J J^T + \mu I)^{-1} e`
(:math:`J^T J + \mu I` for fewer than six joints; :math:`\mu` = ``damping`` ×
:math:`\operatorname{tr} J J^T`, which keeps the step finite at double roots) until the
error is at most ``converged``; its compiled twin is
:func:`dhkin.ik.numeric.compiled.newton_polish` (the same name and signature).
:func:`polish` is the closed form's shorter repair: two pseudo-inverse steps, each
kept only where it lowers the error.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from dhkin import _kernels
from dhkin.errors import DHKinError
from dhkin.transforms import rotation_angle, rotation_log

if TYPE_CHECKING:
    from dhkin.robot import Robot

__all__ = [
    "POLISH_STEPS", "compiled_running", "newton_polish", "polish", "polish_constants",
    "polish_kernel", "pose_distance", "pose_error",
]

FloatArray = npt.NDArray[np.float64]

POLISH_STEPS = 2
"""Pseudo-inverse steps of :func:`polish`."""

STALL_ERROR = 1e-3
"""From ``stall_steps`` on, :func:`newton_polish` stops a row whose error is above this
[m + rad]: a spurious root, not a solution that lost digits."""

_KERNELS = ("auto", "numpy", "numba")


def pose_error(T_target: npt.ArrayLike, T: npt.ArrayLike) -> tuple[FloatArray, FloatArray]:
    r"""The pose error twist :math:`[e_p;\ e_R]` of ``T`` with respect to ``T_target``.

    Parameters
    ----------
    T_target, T : (..., 4, 4) array_like
        Poses in one frame; leading shapes broadcast.

    Returns
    -------
    e_p : (..., 3) ndarray
        :math:`p_{target} - p` [m].
    e_R : (..., 3) ndarray
        Rotation vector of :math:`R_{target} R^T` [rad], in the same frame; its
        norm is the angle between the orientations, in [0, π].

    Examples
    --------
    >>> from dhkin.transforms import rot_z
    >>> e_p, e_R = pose_error(rot_z(0.25), np.eye(4))
    >>> e_R.round(12).tolist()
    [0.0, 0.0, 0.25]
    """
    T_target = np.asarray(T_target, dtype=float)
    T = np.asarray(T, dtype=float)
    e_p = T_target[..., :3, 3] - T[..., :3, 3]
    M = T_target[..., :3, :3] @ np.swapaxes(T[..., :3, :3], -1, -2)
    return e_p, rotation_log(M)


def pose_distance(T_found: Any, T_target: Any) -> FloatArray:
    r"""Position error [m] plus rotation angle [rad] between poses, ``(..., 4, 4)`` → ``(...)``.

    :math:`|p - p^*| + \theta(R^T R^*)`, the angle of :func:`dhkin.transforms.rotation_angle`
    (accurate also for tiny angles): the size of :func:`pose_error`, symmetric in its
    arguments.

    Examples
    --------
    >>> from dhkin.transforms import rot_z, trans_x
    >>> round(float(pose_distance(trans_x(0.5) @ rot_z(0.25), np.eye(4))), 12)
    0.75
    """
    from dhkin.ik.subproblems import _inputs

    xp, T_found, T_target = _inputs(T_found, T_target)  # NumPy, or dhkin.xp.ik's (issue 21)
    if xp is np:
        position = np.linalg.norm(T_found[..., :3, 3] - T_target[..., :3, 3], axis=-1)
        E = np.einsum("...ji,...jk->...ik", T_found[..., :3, :3], T_target[..., :3, :3])
    else:
        offset = T_found[..., :3, 3] - T_target[..., :3, 3]
        position = xp.sqrt(xp.sum(offset * offset, axis=-1))
        E = xp.matrix_transpose(T_found[..., :3, :3]) @ T_target[..., :3, :3]
    return position + rotation_angle(E)


def polish(robot: Robot, q: FloatArray, T: FloatArray, error: FloatArray
           ) -> tuple[FloatArray, FloatArray]:
    r"""Newton steps :math:`\Delta q = J^+ e` on candidates (K, n) that lost digits, vectorized.

    Near a singular set (s5 ~ 1e-9) the closed form's double roots are exact only
    to about :math:`\sqrt{\epsilon}`; a Gauss–Newton step with the pseudo-inverse of
    the geometric Jacobian (singular values below 1e-10 of the largest ignored)
    restores full precision. A step is kept only where it lowers ``error``
    (:func:`pose_distance` of each row); returns the rows and their errors.
    """
    for _ in range(POLISH_STEPS):
        e = np.concatenate(pose_error(T, robot.fk(q)), axis=-1)
        step = np.einsum("kij,kj->ki", np.linalg.pinv(robot.jacobian(q), rcond=1e-10), e)
        trial = q + step
        trial_error = pose_distance(robot.fk(trial), T)
        better = trial_error < error
        q = np.where(better[:, None], trial, q)
        error = np.where(better, trial_error, error)
    return q, error


def newton_polish(
    robot: Robot, targets: FloatArray, q: FloatArray, *, steps: int, converged: float,
    stall_steps: int, stall_ratio: float, damping: float, kernel: str = "auto",
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Newton steps from each row of ``q`` (K, n) towards ``targets`` (K, 4, 4).

    Undamped in effect (``damping`` × trace(J Jᵀ) keeps the step finite at double
    roots), no joint limits; a row stops when its pose error (position [m] plus
    orientation [rad]) is at most ``converged``, or, from step ``stall_steps`` on,
    when it is above :data:`STALL_ERROR` or did not shrink by ``stall_ratio``.

    Parameters
    ----------
    kernel : {"auto", "numpy", "numba"}
        ``"auto"``: compiled where compiled kernels of the solvers already run in this
        process (then this one only costs its load), else NumPy.

    Returns
    -------
    x : (K, n) ndarray
        The refined rows.
    error : (K,) ndarray
        Their pose errors [m + rad] (inf where not finite).
    J : (K, 6, n) ndarray
        Their Jacobians at the last evaluation.

    Examples
    --------
    >>> from dhkin import models
    >>> arm = models.get("jaco")
    >>> q = np.full((1, 6), 0.4)
    >>> x, error, _ = newton_polish(arm, arm.fk(q), q + 1e-6, steps=8, converged=1e-13,
    ...                             stall_steps=4, stall_ratio=0.5, damping=1e-14)
    >>> bool(error[0] < 1e-12), bool(np.allclose(x, q, atol=1e-9))
    (True, True)
    """
    if kernel not in _KERNELS:
        raise DHKinError(f"`kernel` must be 'auto', 'numpy' or 'numba', got {kernel!r}.")
    if kernel == "numba" or (kernel == "auto" and compiled_running()):
        from dhkin.ik.numeric import compiled

        polished = compiled.newton_polish(
            robot, targets, q, steps=steps, converged=converged, stall_steps=stall_steps,
            stall_ratio=stall_ratio, damping=damping)
        if polished is not None:
            return polished
        if kernel == "numba":
            raise DHKinError("`kernel='numba'` needs numba: pip install dhkin[fast].")
    return _newton_numpy(robot, targets, q, steps=steps, converged=converged,
                         stall_steps=stall_steps, stall_ratio=stall_ratio, damping=damping)


def compiled_running() -> bool:
    """Whether :func:`newton_polish` runs compiled with ``kernel="auto"``: where compiled
    kernels of the solvers (numerical, general 6R, closed form) run in this process."""
    return any(map(_kernels.ready, ("numeric", "general-6r", "closed-form")))


def _newton_numpy(
    robot: Robot, targets: FloatArray, q: FloatArray, *, steps: int, converged: float,
    stall_steps: int, stall_ratio: float, damping: float,
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """:func:`newton_polish` in NumPy, all rows together."""
    from dhkin.robot import pose_and_jacobian

    x = np.array(q, dtype=float)
    K, n = x.shape
    targets = np.asarray(targets, dtype=float)
    active = np.arange(K)
    error = np.full(K, np.inf)
    previous = np.full(K, np.inf)
    jacobians = np.zeros((K, 6, n))
    for step_number in range(steps + 1):
        pose, J = pose_and_jacobian(robot, x[active])
        jacobians[active] = J
        e = np.concatenate(pose_error(targets[active], pose), axis=-1)
        error[active] = np.linalg.norm(e[:, :3], axis=-1) + np.linalg.norm(e[:, 3:], axis=-1)
        moving = error[active] > converged
        if step_number >= stall_steps:  # not converging: a spurious root, or stagnation
            moving &= (error[active] < STALL_ERROR) & (
                error[active] < stall_ratio * previous[active])
        previous[active] = error[active]
        if step_number == steps or not np.any(moving):
            break
        active, e, J = active[moving], e[moving], J[moving]
        Jt = np.swapaxes(J, -1, -2)
        if n >= 6:
            JJt = J @ Jt
            mu = damping * np.trace(JJt, axis1=-2, axis2=-1)[:, None, None] * np.eye(6)
            step = (Jt @ np.linalg.solve(JJt + mu, e[..., None]))[..., 0]
        else:
            JtJ = Jt @ J
            mu = damping * np.trace(JtJ, axis1=-2, axis2=-1)[:, None, None] * np.eye(n)
            step = np.linalg.solve(JtJ + mu, (Jt @ e[..., None]))[..., 0]
        moved = x[active] + step
        x[active] = np.where(np.all(np.isfinite(moved), axis=-1)[:, None], moved, x[active])
    return x, np.where(np.isfinite(error), error, np.inf), jacobians


def polish_kernel() -> Any:
    """The compiled loop of :func:`newton_polish`, for compiled kernels to call (the
    refinement of :mod:`dhkin.ik.refine`, the carry of :mod:`dhkin.ik.calibrated`), with
    the arguments of :func:`polish_constants`; None where numba is missing or disabled."""
    from dhkin.ik.numeric import compiled

    return compiled.polish_kernel()


def polish_constants(robot: Robot) -> Any:
    """The constants of ``robot`` that :func:`polish_kernel` reads: ``links``, ``kinds``,
    ``modified``, ``base``, ``tool`` (cached per robot)."""
    from dhkin.ik.numeric import reference

    return reference._chain(robot)
