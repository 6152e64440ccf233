r"""Forward kinematics and the Jacobian on any array library: PyTorch, JAX, CuPy (issue 21).

The one NumPy form of the recurrence and of the Jacobian, written once against the
`array API standard <https://data-apis.org/array-api/>`_ (``dhkin._kernels.chain_numpy``
and :func:`dhkin.robot.pose_and_jacobian` call it with ``xp = numpy``), through
``array_api_compat``: given joint values of shape ``(..., n)`` from any namespace
(``array_namespace(q)``), float32 or float64, it returns the same kind of array on the
same device, in the input's float dtype. :meth:`Robot.fk <dhkin.Robot.fk>`,
:meth:`~dhkin.Robot.fk_all` and :meth:`~dhkin.Robot.jacobian` send any array that is not
NumPy's here (:func:`handles`); NumPy input keeps the compiled path.

Only the standard's operations are used (no NumPy call on the batch), so that
``torch.autograd`` and ``jax.grad`` differentiate every result, ``torch.compile`` and
``jax.jit`` trace it, and it runs on a GPU. :func:`fk_from_table` takes the DH table itself
as an array, ``(n, 4)`` rows of ``(a, alpha, d, theta)`` (the robot's
:attr:`~dhkin.Robot.table`), so that FK is differentiable with respect to the DH parameters:
kinematic calibration by gradient descent (the calibration how-to).

The pose is carried as its rotation columns x, y, z and origin p (each ``(..., 3)``); a
standard-DH link (3.10), :math:`A_i = R_z(\theta_i) T_z(d_i) T_x(a_i) R_x(\alpha_i)`, maps them
to

.. math::
    u = x c_\theta + y s_\theta,\quad w = y c_\theta - x s_\theta,\quad
    p \leftarrow p + d z + a u,\quad
    (x, y, z) \leftarrow (u,\ w c_\alpha + z s_\alpha,\ z c_\alpha - w s_\alpha)

and a modified-DH link (Craig) applies :math:`R_x(\alpha_{i-1}) T_x(a_{i-1})` first, then
:math:`R_z(\theta_i) T_z(d_i)`. Link constants that are Python numbers (a robot's table)
fold away where they are 0 or ±1, as in the NumPy reference; array constants (a table to
differentiate) never do.

Install ``array-api-compat`` with the extra of your library: ``pip install dhkin[torch]``
or ``dhkin[jax]``. Importing dhkin imports neither it nor any array library.

Examples
--------
>>> import array_api_strict as xp
>>> import dhkin
>>> robot = dhkin.models.puma560()
>>> T = robot.fk(xp.zeros(6))
>>> type(T).__module__.split(".")[0], T.shape, T.dtype
('array_api_strict', (4, 4), array_api_strict.float64)
"""

from __future__ import annotations

import math
import sys
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

from dhkin.errors import DHKinError
from dhkin.joints import Convention

if TYPE_CHECKING:
    from dhkin.robot import Robot

__all__ = [
    "NumericSolution",
    "Solutions",
    "fk",
    "fk_all",
    "fk_all_from_table",
    "fk_from_table",
    "handles",
    "ik",
    "ik_numeric",
    "jacobian",
    "jacobian_from_table",
]

_LIBRARIES = frozenset({"torch", "jax", "jaxlib", "cupy", "cupyx", "array_api_strict", "dask",
                        "ndonnx", "sparse", "mlx"})
"""Top-level modules whose arrays this backend serves (besides any ``__array_namespace__``)."""

_BUILTIN = (list, tuple, float, int, complex, bool, str, bytes)


def handles(q: Any) -> bool:
    """Whether ``q`` is an array of a library other than NumPy, which this backend serves.

    NumPy arrays and scalars, lists, tuples and Python numbers return False (they keep the
    NumPy and compiled paths); the check imports nothing.

    Examples
    --------
    >>> import numpy as np
    >>> handles(np.zeros(6)), handles([0.0] * 6)
    (False, False)
    """
    kind = type(q)
    if kind in _BUILTIN or kind.__module__.partition(".")[0] == "numpy":
        return False
    return kind.__module__.partition(".")[0] in _LIBRARIES or hasattr(q, "__array_namespace__")


# ---------------------------------------------------------------------- public functions


def fk(robot: Robot, q: Any) -> Any:
    """Pose of the tool in the world, ``base @ T_n^0(q) @ tool`` (3.5), ``(..., 4, 4)``.

    Parameters
    ----------
    robot : Robot
    q : (..., n) array
        Joint values [rad or m], an array of any array-API library (integers become
        float64).

    Returns
    -------
    T : (..., 4, 4) array
        Of ``q``'s namespace, device and float dtype.

    Raises
    ------
    DHKinError
        If ``q`` has the wrong last axis, is not real, or (where its values can be read
        without tracing: not inside ``jax.jit``) has a non-finite entry.
    """
    return _run_robot(robot, q, "fk")


def fk_all(robot: Robot, q: Any) -> Any:
    """Frames 0..n in world coordinates, ``(..., n+1, 4, 4)``: base @ T_i^0 (no tool)."""
    return _run_robot(robot, q, "fk_all")


def jacobian(robot: Robot, q: Any) -> Any:
    r"""Geometric Jacobian ``(..., 6, n)`` of the tool frame, rows ``[v; ω]`` in the world.

    The columns of :meth:`Robot.jacobian <dhkin.Robot.jacobian>`: revolute
    :math:`[z \times (o_e - o);\ z]`, prismatic :math:`[z;\ 0]`, with z, o of frame i-1
    (standard DH) or frame i (modified DH) and :math:`o_e` the tool origin.
    """
    return _run_robot(robot, q, "jacobian")


def fk_from_table(
    table: Any,
    q: Any,
    *,
    kinds: str,
    convention: str = "standard",
    base: Any = None,
    tool: Any = None,
) -> Any:
    """FK of the chain whose DH table is the array ``table``, differentiable in it.

    Parameters
    ----------
    table : (n, 4) array
        One row ``(a, alpha, d, theta)`` per link at q = 0, as :attr:`Robot.table
        <dhkin.Robot.table>`: θ is a revolute link's offset, d a prismatic link's.
        An array of ``q``'s namespace (a ``torch`` tensor with ``requires_grad``, a JAX
        array under ``jax.grad``); its gradient is the calibration gradient.
    q : (..., n) array
        Joint values: revolute :math:`\\theta_i = q_i + \\theta`, prismatic
        :math:`d_i = q_i + d`.
    kinds : str
        One letter per link, ``"R"`` or ``"P"`` (:attr:`Robot.kinds <dhkin.Robot.kinds>`).
    convention : {"standard", "modified"}
    base, tool : (4, 4) array or array_like, optional
        Frame 0 in the world and the tool in frame n; arrays of the namespace are
        differentiated too. Identity by default.

    Returns
    -------
    T : (..., 4, 4) array
        In the float dtype of ``q`` and ``table`` together.

    Examples
    --------
    >>> import array_api_strict as xp
    >>> import dhkin
    >>> robot = dhkin.models.puma560()
    >>> table = xp.asarray(robot.table.tolist())
    >>> T = fk_from_table(table, xp.zeros((2, 6)), kinds=robot.kinds)
    >>> T.shape, bool(xp.all(xp.abs(T[0, ...] - xp.asarray(robot.fk([0.0] * 6).tolist())) < 1e-12))
    ((2, 4, 4), True)
    """
    return _run_table(table, q, kinds, convention, base, tool, "fk")


def fk_all_from_table(
    table: Any,
    q: Any,
    *,
    kinds: str,
    convention: str = "standard",
    base: Any = None,
    tool: Any = None,
) -> Any:
    """Frames 0..n ``(..., n+1, 4, 4)`` of the chain of ``table`` (see :func:`fk_from_table`).

    ``tool`` is accepted for symmetry and not applied (the frames end at frame n).
    """
    return _run_table(table, q, kinds, convention, base, tool, "fk_all")


def jacobian_from_table(
    table: Any,
    q: Any,
    *,
    kinds: str,
    convention: str = "standard",
    base: Any = None,
    tool: Any = None,
) -> Any:
    """Geometric Jacobian ``(..., 6, n)`` of the chain of ``table`` (see :func:`fk_from_table`)."""
    return _run_table(table, q, kinds, convention, base, tool, "jacobian")


# ---------------------------------------------------------------------- inputs


def _compat() -> Any:
    """The ``array_api_compat`` module, or an ImportError naming the extras."""
    try:
        import array_api_compat
    except ImportError:
        raise ImportError(
            "arrays other than NumPy's need array-api-compat: "
            "pip install 'dhkin[torch]' or 'dhkin[jax]' (or array-api-compat itself)."
        ) from None
    return array_api_compat


def _joint_values(compat: Any, xp: Any, q: Any, n: int, name: str = "q") -> Any:
    """``q`` checked: real, last axis n, finite where readable; integers become float64."""
    if q.ndim == 0 or q.shape[-1] != n:
        raise DHKinError(
            f"`{name}` must have shape (..., {n}) for a {n}-joint robot, got {tuple(q.shape)}."
        )
    if xp.isdtype(q.dtype, "integral"):
        q = xp.astype(q, xp.float64)
    elif not xp.isdtype(q.dtype, "real floating"):
        raise DHKinError(f"`{name}` must hold real numbers, got dtype {q.dtype}.")
    _check_finite(compat, xp, q, name, "joint")
    return q


def _check_finite(compat: Any, xp: Any, values: Any, name: str, what: str) -> None:
    """A DHKinError naming the first non-finite column of ``values`` (..., m); nothing is
    read from a lazy array (a tracer of ``jax.jit`` or ``jax.grad``, a dask array), whose
    NaN then propagates."""
    if compat.is_jax_array(values):  # is_lazy_array says True of every JAX array
        if isinstance(values, sys.modules["jax"].core.Tracer):
            return
    elif compat.is_lazy_array(values):
        return
    if compat.size(values) == 0:
        return
    finite = xp.isfinite(values)
    if bool(xp.all(finite)):
        return
    columns = xp.all(xp.reshape(finite, (-1, values.shape[-1])), axis=0)
    bad = next(j for j in range(values.shape[-1]) if not bool(columns[j]))
    raise DHKinError(f"`{name}`: {what} {bad + 1} must be finite, got a NaN or infinite value.")


def _run_robot(robot: Robot, q: Any, output: str) -> Any:
    """A robot's chain (its compiled constants, as Python numbers) on ``q``."""
    compat = _compat()
    xp = compat.array_namespace(q)
    q = _joint_values(compat, xp, q, robot.n)
    chain = robot._chain
    base = chain.base.tolist() if chain.has_base else None
    tool = chain.tool.tolist() if chain.has_tool else None
    return _evaluate(xp, compat.device(q), q, chain.terms, chain.modified, base, tool, output)


def _run_table(
    table: Any, q: Any, kinds: str, convention: str, base: Any, tool: Any, output: str
) -> Any:
    """The chain of an array table on ``q``."""
    compat = _compat()
    if not isinstance(kinds, str) or not kinds or set(kinds.upper()) - {"R", "P"}:
        raise DHKinError(f"`kinds` must be a string of 'R'/'P' letters, got {kinds!r}.")
    kinds = kinds.upper()
    n = len(kinds)
    modified = Convention.parse(convention) is Convention.MODIFIED
    xp = compat.array_namespace(q, table)
    if tuple(table.shape) != (n, 4):
        raise DHKinError(
            f"`table` must have shape ({n}, 4), one (a, alpha, d, theta) row per joint of "
            f"{kinds!r}, got {tuple(table.shape)}."
        )
    if not xp.isdtype(table.dtype, ("real floating", "integral")):
        raise DHKinError(f"`table` must hold real numbers, got dtype {table.dtype}.")
    q = _joint_values(compat, xp, q, n)
    dtype = xp.result_type(q.dtype, table.dtype) if xp.isdtype(
        table.dtype, "real floating") else q.dtype
    q = xp.astype(q, dtype)
    table = xp.astype(table, dtype)
    _check_finite(compat, xp, table, "table", "column of row")
    where = compat.device(q)
    alpha = table[:, 1]
    cos_alpha, sin_alpha = xp.cos(alpha), xp.sin(alpha)
    links = [
        (kind == "P", table[i, 0], cos_alpha[i], sin_alpha[i], table[i, 2], table[i, 3])
        for i, kind in enumerate(kinds)
    ]
    frames = [_as_frame(compat, xp, value, name, dtype, where)
              for value, name in ((base, "base"), (tool, "tool"))]
    return _evaluate(xp, where, q, links, modified, frames[0], frames[1], output)


def _as_frame(compat: Any, xp: Any, value: Any, name: str, dtype: Any, where: Any) -> Any:
    """``base``/``tool`` of :func:`fk_from_table`: None, an array of the namespace (kept,
    so that it is differentiated), or a rigid transform as NumPy checks it (to numbers)."""
    if value is None:
        return None
    if handles(value):
        if compat.array_namespace(value) is not xp or tuple(value.shape) != (4, 4):
            raise DHKinError(
                f"`{name}` must be one 4x4 transform of q's array library, got "
                f"{type(value).__name__} of shape {tuple(value.shape)}."
            )
        value = xp.astype(value, dtype)
        _check_finite(compat, xp, value, name, "column")
        return value
    from dhkin._validate import as_transform

    checked = as_transform(value, name=name)
    if checked.shape != (4, 4):
        raise DHKinError(f"`{name}` must be one 4x4 transform, got shape {checked.shape}.")
    return checked.tolist()


# ---------------------------------------------------------------------- the recurrence

Link = tuple[bool, Any, Any, Any, Any, Any]
"""prismatic, a, cos α, sin α, d, θ: Python floats (a robot's) or 0-d arrays (a table's)."""


def _is(value: Any, number: float) -> bool:
    """Whether ``value`` is the Python number ``number`` (an array never is)."""
    return isinstance(value, float) and value == number


def _turn(u: Any, v: Any, c: Any, s: Any) -> tuple[Any, Any]:
    """Columns u, v turned by the angle of cosine c and sine s: ``(u c + v s, v c - u s)``;
    Python numbers c, s of 0 and ±1 fold away (a twist of 0, ±π/2 or π: no arithmetic)."""
    if isinstance(c, float) and isinstance(s, float):
        if s == 0.0:
            return (u, v) if c > 0 else (-u, -v)
        if c == 0.0:
            return (v, -u) if s > 0 else (-v, u)
    return u * c + v * s, v * c - u * s


def _add(p: Any, length: Any, axis: Any) -> Any:
    """``p + length * axis``, nothing where length is the number 0."""
    return p if _is(length, 0.0) else p + length * axis


def _cos_sin(xp: Any, angle: Any) -> tuple[Any, Any]:
    if isinstance(angle, float):
        return (1.0, 0.0) if angle == 0.0 else (math.cos(angle), math.sin(angle))
    return xp.cos(angle), xp.sin(angle)


Columns = tuple[Any, Any, Any, Any]
"""A frame as its rotation columns x, y, z and origin p, each of shape ``(3, ...)`` (the
batch last: NumPy's inner loops then run along the batch, not over 3 entries)."""


def _frames(xp: Any, q: Any, links: Sequence[Link], modified: bool, start: Columns,
            every: bool) -> list[Columns]:
    """Frames 0..n (``every``) or frame n alone of ``q`` (..., n), from frame 0 ``start``
    (columns of shape (3, ...) that broadcast against the batch).

    The one form of the recurrence (3.5): for every array library, NumPy's included
    (:func:`dhkin._kernels.chain_numpy` calls it with ``xp = numpy``). It uses only
    indexing, ``cos``, ``sin`` and arithmetic.
    """
    x, y, z, p = start
    frames = [start]
    for i, (prismatic, a, ca, sa, d, theta) in enumerate(links):
        variable = q[..., i]
        if prismatic:
            ct, st = _cos_sin(xp, theta)
            dz = variable if _is(d, 0.0) else variable + d
        else:
            angle = variable if _is(theta, 0.0) else variable + theta
            ct, st, dz = xp.cos(angle), xp.sin(angle), d
        if modified:  # R_x(α_{i-1}) T_x(a_{i-1}) R_z(θ_i) T_z(d_i)
            p = _add(p, a, x)
            y, z = _turn(y, z, ca, sa)
            x, y = _turn(x, y, ct, st)
            p = _add(p, dz, z)
        else:  # R_z(θ_i) T_z(d_i) T_x(a_i) R_x(α_i), (3.10)
            x, w = _turn(x, y, ct, st)
            p = _add(_add(p, dz, z), a, x)
            y, z = _turn(w, z, ca, sa)
        if every:
            frames.append((x, y, z, p))
    return frames if every else [(x, y, z, p)]


def _start(xp: Any, where: Any, q: Any, base: Any) -> Columns:
    """Frame 0 (``base``: None, a 4x4 list of numbers or a (4, 4) array) as columns
    (3, ...) broadcast to the batch of ``q``."""
    shape = (3, *q.shape[:-1])
    ones = (3,) + (1,) * (len(shape) - 1)
    if base is None:
        columns = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [0.0, 0.0, 0.0]]
        start = [xp.asarray(column, dtype=q.dtype, device=where) for column in columns]
    elif isinstance(base, list):
        start = [xp.asarray([base[r][c] for r in range(3)], dtype=q.dtype, device=where)
                 for c in range(4)]
    else:
        start = [base[:3, c] for c in range(4)]
    x, y, z, p = (xp.broadcast_to(xp.reshape(column, ones), shape) for column in start)
    return x, y, z, p


def _with_tool(columns: Columns, tool: Any) -> Columns:
    """Columns of ``T @ tool``; ``tool`` a 4x4 list of numbers or a (4, 4) array."""
    x, y, z, p = columns
    t = tool if isinstance(tool, list) else [[tool[r, c] for c in range(4)] for r in range(4)]
    return (
        x * t[0][0] + y * t[1][0] + z * t[2][0],
        x * t[0][1] + y * t[1][1] + z * t[2][1],
        x * t[0][2] + y * t[1][2] + z * t[2][2],
        p + x * t[0][3] + y * t[1][3] + z * t[2][3],
    )


def _matrix(xp: Any, where: Any, columns: Columns) -> Any:
    """The ``(..., 4, 4)`` transform of rotation columns x, y, z and origin p (3, ...)."""
    x, y, z, p = columns
    rows = [xp.stack([x[r, ...], y[r, ...], z[r, ...], p[r, ...]], axis=-1) for r in range(3)]
    bottom = xp.asarray([0.0, 0.0, 0.0, 1.0], dtype=x.dtype, device=where)
    rows.append(xp.broadcast_to(bottom, rows[0].shape))
    return xp.stack(rows, axis=-2)


def _jacobian(xp: Any, z: Sequence[Any], o: Sequence[Any], tip: Sequence[Any],
              revolute: Any) -> Any:
    r"""The geometric Jacobian ``(..., 6, n)``, rows :math:`[v; \omega]`: a revolute column
    :math:`[z \times (o_e - o);\ z]`, a prismatic one :math:`[z;\ 0]`.

    The one form of the Jacobian (the seed's (3.8)–(3.9)), for every array library:
    :func:`dhkin.robot.pose_and_jacobian` calls it with ``xp = numpy``. ``z``, ``o``: the
    three components, each ``(..., n)``, of the axis and a point of each joint; ``tip``:
    those of the tool origin :math:`o_e`, each ``(..., 1)``; ``revolute``: ``(n,)`` bool.
    """
    r = [tip[k] - o[k] for k in range(3)]
    linear = (z[1] * r[2] - z[2] * r[1], z[2] * r[0] - z[0] * r[2], z[0] * r[1] - z[1] * r[0])
    zero = xp.zeros_like(z[0])
    rows = [xp.where(revolute, linear[k], z[k]) for k in range(3)]
    rows += [xp.where(revolute, z[k], zero) for k in range(3)]
    return xp.stack(rows, axis=-2)


def _evaluate(
    xp: Any,
    where: Any,
    q: Any,
    links: Sequence[Link],
    modified: bool,
    base: Any,
    tool: Any,
    output: str,
) -> Any:
    """``fk``, ``fk_all`` or ``jacobian`` of the chain on ``q`` (..., n)."""
    start = _start(xp, where, q, base)
    if output == "fk":
        last = _frames(xp, q, links, modified, start, every=False)[0]
        return _matrix(xp, where, last if tool is None else _with_tool(last, tool))
    frames = _frames(xp, q, links, modified, start, every=True)
    if output == "fk_all":
        return xp.stack([_matrix(xp, where, frame) for frame in frames], axis=-3)
    tip_frame = frames[-1] if tool is None else _with_tool(frames[-1], tool)
    tool_origin = tip_frame[3]
    axes = frames[1:] if modified else frames[:-1]  # the frame that joint i turns
    z = [xp.stack([frame[2][k, ...] for frame in axes], axis=-1) for k in range(3)]
    o = [xp.stack([frame[3][k, ...] for frame in axes], axis=-1) for k in range(3)]
    tip = [xp.expand_dims(tool_origin[k, ...], axis=-1) for k in range(3)]
    revolute = xp.asarray([not link[0] for link in links], device=where)
    J = _jacobian(xp, z, o, tip, revolute)
    return (_matrix(xp, where, tip_frame), J) if output == "pose_and_jacobian" else J


def _pose_and_jacobian(robot: Robot, q: Any) -> tuple[Any, Any]:
    """The tool pose ``(..., 4, 4)`` and the Jacobian ``(..., 6, n)`` of ``q`` from one pass
    of the recurrence (as :func:`dhkin.robot.pose_and_jacobian` on NumPy); ``q`` is trusted
    (checked by the caller)."""
    xp = _compat().array_namespace(q)
    chain = robot._chain
    base = chain.base.tolist() if chain.has_base else None
    tool = chain.tool.tolist() if chain.has_tool else None
    pose, J = _evaluate(xp, _compat().device(q), q, chain.terms, chain.modified, base, tool,
                        "pose_and_jacobian")
    return pose, J


from dhkin.xp.ik import Solutions, ik  # noqa: E402  (the closed-form IK, issue 21 part 2)


def _robot_ik(robot: Robot, T: Any, q_near: Any, limits: bool, method: str,
              unsupported: dict[str, Any], options: dict[str, Any]) -> Any:
    """:meth:`Robot.ik <dhkin.Robot.ik>` for poses of another array library than NumPy.

    ``method="analytic"``: :func:`ik` (every closed-form branch, with masks; a robot without
    a closed form raises :class:`~dhkin.NoClosedFormError`); ``"numeric"``:
    :func:`ik_numeric` (one solution per pose); ``"auto"``: the closed form where the robot
    has one, else the numerical IK. ``unsupported`` are the options of the NumPy path that
    the array path does not take (``pose_tol``, ``fixed``, ``arm_angle``): one that is set
    raises, as does an option that :func:`ik_numeric` does not take.
    """
    from dhkin.ik import METHODS
    from dhkin.xp import numeric

    if method not in METHODS:
        raise DHKinError(f"`method` must be one of {', '.join(METHODS)}, got {method!r}.")
    given = sorted(name for name, value in unsupported.items() if value is not None)
    if given:
        raise DHKinError(
            f"{', '.join(f'`{name}`' for name in given)}: not taken on the array path "
            "(arrays other than NumPy's); pass NumPy arrays for it."
        )
    unknown = sorted(set(options) - numeric._OPTIONS)
    if unknown or (options and method == "analytic"):
        raise DHKinError(
            f"unknown option(s) {', '.join(map(repr, unknown or sorted(options)))} for ik on "
            f"the array path; the numerical IK takes {', '.join(sorted(numeric._OPTIONS))}."
        )
    if method == "auto" and not options:
        from dhkin.errors import NoClosedFormError
        from dhkin.ik.closed_form import plan_of

        try:
            plan_of(robot)
        except NoClosedFormError:
            method = "numeric"
    if method == "numeric" or options:
        return numeric.ik_numeric(robot, T, q_near, limits=limits, **options)
    return ik(robot, T, q_near, limits=limits)


def __getattr__(name: str) -> Any:
    """``ik_numeric`` and ``NumericSolution`` (:mod:`dhkin.xp.numeric`), imported on first
    use: they import the numeric solver's constants, which import :mod:`dhkin.robot`."""
    if name in ("ik_numeric", "NumericSolution"):
        from dhkin.xp import numeric

        return getattr(numeric, name)
    raise AttributeError(f"module 'dhkin.xp' has no attribute {name!r}")
