r"""Serial robots in the DH convention: forward kinematics (seed §3.1–3.2).

A :class:`Robot` is its DH table (one joint per link), the convention of that
table, and two constant transforms: ``base`` (frame 0 in the world) and ``tool``
(the tool in frame n). Its forward kinematics is

.. math:: T_{world,tool}(q) = \text{base}\; A_1(q_1) \cdots A_n(q_n)\; \text{tool}

(3.5), evaluated for any leading batch shape with one vectorized code path.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from functools import cache, cached_property
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from dhkin import _kernels
from dhkin import xp as _xp
from dhkin._validate import (
    as_dh_row,
    as_flag,
    as_float_array,
    as_joint_values,
    as_limits,
    as_tolerance,
    as_transform,
    check_radians,
    warn_length_scale,
    warn_radian_like,
)
from dhkin.errors import DHKinError, RobotDefinitionError
from dhkin.joints import Convention, Joint, Prismatic, Revolute
from dhkin.transforms import inverse

if TYPE_CHECKING:
    import os

    from dhkin.ik.family import IKFamily
    from dhkin.ik.path import PathResult
    from dhkin.ik.reach import Reachability
    from dhkin.ik.result import IKBatchResult, IKResult
    from dhkin.manipulability import SingularityReport

__all__ = ["Robot", "pose_and_jacobian"]

FloatArray = npt.NDArray[np.float64]


def _as_frame(value: Any, name: str) -> FloatArray:
    if value is None:
        frame = np.eye(4)
    else:
        try:
            frame = as_transform(value, name=name).copy()
        except DHKinError as error:
            raise RobotDefinitionError(str(error), field=name) from None
        if frame.shape != (4, 4):
            raise RobotDefinitionError(
                f"`{name}` must be one 4x4 transform, got shape {frame.shape}.", field=name
            )
    frame.setflags(write=False)
    return frame


@dataclass(frozen=True, eq=False)
class Robot:
    """A serial manipulator: joints 1..n, frames 0..n (seed §3.1).

    Parameters
    ----------
    joints : sequence of Revolute or Prismatic
        Joint i carries the DH row of link i (for ``convention="modified"``, the
        row of Craig's table: ``a`` and ``alpha`` are :math:`a_{i-1}`, :math:`\\alpha_{i-1}`).
    convention : {"standard", "modified"}
        The DH convention of every link.
    base : (4, 4) array_like, optional
        Pose of frame 0 in the world; identity by default.
    tool : (4, 4) array_like, optional
        Pose of the tool in frame n; identity by default.
    name : str
        A label.

    Examples
    --------
    >>> robot = Robot.from_table([(1.0, 0, 0, 0), (1.0, 0, 0, 0)], joints="RR")
    >>> robot.fk([0.0, np.pi / 2])[:2, 3].round(12)
    array([1., 1.])
    """

    joints: tuple[Joint, ...]
    convention: Convention = Convention.STANDARD
    base: FloatArray = None  # type: ignore[assignment]
    tool: FloatArray = None  # type: ignore[assignment]
    name: str = ""

    def __post_init__(self) -> None:
        joints = tuple(self.joints) if isinstance(self.joints, Iterable) else None
        if not joints:
            raise RobotDefinitionError("a robot needs at least one joint.", field="joints")
        for i, joint in enumerate(joints, start=1):
            if not isinstance(joint, (Revolute, Prismatic)):
                raise RobotDefinitionError(
                    f"joint {i}: must be a Revolute or Prismatic joint, got {joint!r}.",
                    joint=i,
                    field="kind",
                )
        object.__setattr__(self, "joints", joints)
        object.__setattr__(self, "convention", Convention.parse(self.convention))
        object.__setattr__(self, "base", _as_frame(self.base, "base"))
        object.__setattr__(self, "tool", _as_frame(self.tool, "tool"))
        if not isinstance(self.name, str):
            raise RobotDefinitionError(f"`name` must be a string, got {self.name!r}.", field="name")

    # ------------------------------------------------------------------ construction

    @classmethod
    def from_table(
        cls,
        rows: Sequence[Sequence[float]] | npt.ArrayLike,
        joints: str | Sequence[str] = "",
        convention: str | Convention = "standard",
        *,
        degrees: bool = False,
        qlim: Sequence[Sequence[float] | None] | npt.ArrayLike | None = None,
        names: Sequence[str | None] | None = None,
        base: npt.ArrayLike | None = None,
        tool: npt.ArrayLike | None = None,
        name: str = "",
    ) -> Robot:
        """A robot from a link table, one ``(a, alpha, d, theta)`` row per link.

        Parameters
        ----------
        rows : (n, 4) array_like
            The link table in the seed's column order. θ is the offset of a
            revolute link, d the offset of a prismatic one.
        joints : str or sequence of str
            One letter per link, ``"R"`` or ``"P"`` (``"RRP"`` or ``["R", "R", "P"]``);
            all revolute by default.
        convention : {"standard", "modified"}
            The table's DH convention.
        degrees : bool
            Angles (α, θ and revolute limits) are in degrees.
        qlim : sequence of (low, high) or None, optional
            Limits per joint, in the joint's units.
        names : sequence of str, optional
            Joint names.
        base, tool : (4, 4) array_like, optional
            See :class:`Robot`.
        name : str
            A label.

        Raises
        ------
        RobotDefinitionError
            Naming the joint and the field at fault; also for an angle beyond what
            radians allow (a twist, a revolute offset or a prismatic θ beyond ±2π, a revolute
            limit beyond ±4π): a table in degrees needs ``degrees=True``.

        Warns
        -----
        UnitWarning
            If the lengths add up past ``dhkin._validate.ARM_LENGTH_WARNING`` (20 m):
            a table in millimetres, usually.
        """
        try:
            table = list(rows)  # type: ignore[arg-type]
        except TypeError:
            raise RobotDefinitionError(
                f"`rows` must be a sequence of (a, alpha, d, theta) rows, got {rows!r}."
            ) from None
        n = len(table)
        kinds = _kinds_of(joints, n)
        limits = _per_joint(qlim, n, "qlim")
        labels = _per_joint(names, n, "names")
        scale = np.pi / 180.0 if as_flag(degrees, "degrees") else 1.0
        built: list[Joint] = []
        for i, (row, kind) in enumerate(zip(table, kinds), start=1):
            a, alpha, d, theta = as_dh_row(row, i)
            limit = as_limits(limits[i - 1], joint=i)
            if limit is not None and kind == "R":
                limit = (limit[0] * scale, limit[1] * scale)
            try:
                if kind == "R":
                    built.append(Revolute(a, alpha * scale, d, theta * scale, limit, labels[i - 1]))
                elif kind == "P":
                    built.append(
                        Prismatic(a, alpha * scale, theta * scale, d, limit, labels[i - 1])
                    )
                else:
                    raise RobotDefinitionError(
                        f"joint {i}: kind must be 'R' (revolute) or 'P' (prismatic), got {kind!r}.",
                        joint=i,
                        field="kind",
                    )
            except RobotDefinitionError as error:
                if error.joint is not None:
                    raise
                raise RobotDefinitionError(
                    f"joint {i}: {error}", joint=i, field=error.field
                ) from None
        hint = (
            "is the table in degrees? Pass degrees=True." if not degrees
            else "with degrees=True, give angles in degrees."
        )
        check_radians(built, "", hint)
        warn_length_scale(
            built, "", "is the table in millimetres? Divide the lengths by 1000.", stacklevel=2
        )
        if degrees:
            warn_radian_like(built, "", "with degrees=True, give angles in degrees.",
                             stacklevel=2)
        return cls(tuple(built), Convention.parse(convention), base, tool, name)  # type: ignore[arg-type]

    # ------------------------------------------------------------------ structure

    @property
    def n(self) -> int:
        """Number of joints."""
        return len(self.joints)

    @cached_property
    def kinds(self) -> str:
        """One letter per joint, ``"R"`` or ``"P"`` (for example ``"RRPRRR"``)."""
        return "".join(joint.kind for joint in self.joints)

    @cached_property
    def qlim(self) -> FloatArray:
        """Joint limits ``(2, n)``: row 0 lower, row 1 upper, ±inf where unlimited."""
        limits = np.array(
            [joint.qlim if joint.qlim is not None else (-np.inf, np.inf) for joint in self.joints],
            dtype=float,
        ).T
        limits.setflags(write=False)
        return limits

    @cached_property
    def table(self) -> FloatArray:
        """The link table ``(n, 4)``: ``(a, alpha, d, theta)`` at q = 0."""
        table = np.array([joint.dh_row(0.0) for joint in self.joints], dtype=float)
        table.setflags(write=False)
        return table

    @cached_property
    def _revolute(self) -> tuple[bool, ...]:
        """Which joints are revolute, one bool per joint."""
        return tuple(kind == "R" for kind in self.kinds)

    @property
    def packed_chain(self) -> FloatArray:
        """Internal (for dhkin's compiled kernels, not part of the public API): the DH
        table, base and tool packed into one flat array (:attr:`dhkin._kernels.Chain.packed`),
        built once per robot. The compiled IK solvers check their solutions with it, by
        the same forward kinematics as :meth:`fk`."""
        return self._chain.packed

    @cached_property
    def _chain(self) -> _kernels.Chain:
        return _kernels.compile_chain(
            np.asarray(self.table),
            self.kinds,
            self.convention is Convention.MODIFIED,
            np.asarray(self.base),
            np.asarray(self.tool),
        )

    def within_limits(self, q: npt.ArrayLike, tol: float = 0.0) -> npt.NDArray[np.bool_]:
        """Whether every joint of ``q`` (..., n) lies within its limits (± ``tol`` >= 0)."""
        tol = as_tolerance(tol)
        q = as_joint_values(q, self.n)
        return np.all((q >= self.qlim[0] - tol) & (q <= self.qlim[1] + tol), axis=-1)

    # ------------------------------------------------------------------ kinematics

    def _link(self, i: int, qi: npt.ArrayLike) -> FloatArray:
        """:math:`A_i` at ``qi`` (...): :meth:`_product` of link i alone."""
        return self._product(i - 1, i, np.asarray(qi, dtype=float)[..., None])

    def _product(self, i: int, j: int, q: FloatArray) -> FloatArray:
        """:math:`A_{i+1} \\cdots A_j` (i < j) at ``q`` (..., j - i), the values of those joints.

        The DH recurrence of the forward kinematics (:func:`dhkin._kernels.chain_numpy`) on
        the links i+1..j, without base and tool: one NumPy form of (3.5) for ``fk``, ``T``
        and ``A`` (the formula of one A-matrix is :func:`dhkin.joints.dh_transform`).
        """
        chain = _kernels.compile_chain(
            np.asarray(self.table)[i:j], self.kinds[i:j], self.convention is Convention.MODIFIED,
            np.eye(4), np.eye(4),
        )
        out = _kernels.chain_numpy(q.reshape(-1, j - i), chain, all_frames=False)
        return out.reshape(*q.shape[:-1], 4, 4)

    def A(self, i: int, qi: npt.ArrayLike) -> FloatArray:
        """The link transform :math:`A_i(q_i)` (3.10), ``(..., 4, 4)``; i in 1..n.

        Examples
        --------
        >>> robot = Robot.from_table([(0.5, 0, 0, 0)], joints="R")
        >>> robot.A(1, 0.0)[0, 3]
        np.float64(0.5)
        """
        i = self._check_index(i, 1, "i")
        qi = as_float_array(qi, "qi")
        if not np.all(np.isfinite(qi)):
            raise DHKinError(f"`qi` for joint {i} must be finite, got {qi}.")
        return self._link(i, qi)

    def T(self, i: int, j: int, q: npt.ArrayLike) -> FloatArray:
        r"""The transform :math:`T_j^i` (3.3): frame j in frame i, frames 0..n.

        :math:`T_j^i = A_{i+1} \cdots A_j` for i < j, the identity for i = j and
        :math:`(T_i^j)^{-1}` for j < i. Neither ``base`` nor ``tool`` is applied.
        """
        i = self._check_index(i, 0, "i")
        j = self._check_index(j, 0, "j")
        q = as_joint_values(q, self.n)
        if j < i:
            return inverse(self.T(j, i, q))
        if i == j:
            return np.broadcast_to(np.eye(4), (*q.shape[:-1], 4, 4)).copy()
        return self._product(i, j, q[..., i:j])

    def fk(self, q: npt.ArrayLike) -> FloatArray:
        """Pose of the tool in the world, ``base @ T_n^0(q) @ tool`` (3.5).

        Parameters
        ----------
        q : (..., n) array_like
            Joint values [rad or m].

        Returns
        -------
        T : (..., 4, 4) ndarray

        Raises
        ------
        DHKinError
            If ``q`` has the wrong length or a non-finite entry.
        """
        kernels = _kernels.compiled
        if (
            kernels is not None
            and type(q) is np.ndarray
            and q.dtype == _FLOAT64
            and q.shape == (self.n,)
        ):  # the fast path for one configuration, taken first
            pose = np.empty((4, 4))
            if not kernels[1](q, self._chain.packed, pose):
                as_joint_values(q, self.n)  # raises, naming the joint
            return pose
        if type(q) is not np.ndarray and _xp.handles(q):  # PyTorch, JAX, CuPy: issue 21
            return _xp.fk(self, q)
        return self._evaluate(q, all_frames=False)

    def fk_all(self, q: npt.ArrayLike) -> FloatArray:
        """Frames 0..n in world coordinates, ``(..., n+1, 4, 4)``: base @ T_i^0 (no tool)."""
        if type(q) is not np.ndarray and _xp.handles(q):  # PyTorch, JAX, CuPy: issue 21
            return _xp.fk_all(self, q)
        return self._evaluate(q, all_frames=True)

    def _evaluate(self, q: Any, all_frames: bool) -> FloatArray:
        chain = self._chain
        kernels = _kernels.compiled
        if kernels is None:  # NumPy, unless the size rule says compiling pays (_kernels.wanted)
            values = as_joint_values(q, self.n)
            kernels = _kernels.fk_kernels(values.size // self.n if self.n else 1)
        if kernels is None:
            out = _kernels.chain_numpy(values.reshape(-1, self.n), chain, all_frames)
        else:
            batch, single, parallel = kernels
            values = _kernels_input(q, self.n)
            if values.ndim == 1 and not all_frames:
                pose = np.empty((4, 4))
                if not single(values, chain.packed, pose):
                    as_joint_values(values, self.n)  # raises, naming the joint
                return pose
            flat = np.ascontiguousarray(values.reshape(-1, self.n))
            out = np.empty((flat.shape[0], self.n + 1 if all_frames else 1, 4, 4))
            kernel = parallel if len(flat) >= _kernels.PARALLEL_MIN else batch
            if kernel(flat, chain.packed, out):
                as_joint_values(values, self.n)  # raises, naming the joint
        core = (self.n + 1, 4, 4) if all_frames else (4, 4)
        return out.reshape(*values.shape[:-1], *core)

    def jacobian(self, q: npt.ArrayLike) -> FloatArray:
        r"""Geometric Jacobian ``(..., 6, n)`` of the tool frame, rows ``[v; ω]`` in the world.

        Standard DH: a revolute column is :math:`[z_{i-1} \times (o_e - o_{i-1});\ z_{i-1}]`,
        a prismatic one :math:`[z_{i-1};\ 0]`. Modified DH uses :math:`z_i, o_i`, the
        frame that joint i turns. :math:`o_e` is the tool origin (after ``tool``).
        See :func:`pose_and_jacobian`, which gives the tool pose with it.
        """
        if type(q) is not np.ndarray and _xp.handles(q):  # PyTorch, JAX, CuPy: issue 21
            return _xp.jacobian(self, q)
        return pose_and_jacobian(self, q)[1]

    def manipulability(self, q: npt.ArrayLike, *, rows: str = "all") -> FloatArray:
        """Yoshikawa's manipulability ``(...)``; see :func:`dhkin.manipulability.manipulability`."""
        from dhkin.manipulability import manipulability

        return manipulability(self, q, rows=rows)

    def singularity(self, q: npt.ArrayLike, *, tol: float = 1e-8) -> SingularityReport:
        """Rank and lost directions of J; see :func:`dhkin.manipulability.singularity`."""
        from dhkin.manipulability import singularity

        return singularity(self, q, tol=tol)

    def ik(
        self,
        T: npt.ArrayLike,
        q_near: npt.ArrayLike | None = None,
        limits: bool = True,
        method: str = "auto",
        *,
        pose_tol: float | None = None,
        fixed: dict[int, Any] | None = None,
        arm_angle: npt.ArrayLike | None = None,
        **options: Any,
    ) -> IKResult | IKBatchResult:
        """Every joint solution of ``fk(q) = T`` (4.2); see :func:`dhkin.ik.solve`.

        ``fixed={k: value}`` holds joint k (1..n) at ``value`` and returns every
        solution of the other joints (:mod:`dhkin.ik.locked`). ``pose_tol`` accepts a
        rotation orthonormal to within it [largest entry of
        ``|RᵀR − I|``; default :data:`dhkin.tolerances.POSE_TOL`, 1e-5, which covers
        6 printed decimals] and projects it onto the nearest rotation first;
        ``result.pose_defect`` says by how much it was off. ``arm_angle=psi`` gives every
        solution of a 7-joint S-R-S arm at that arm angle (:mod:`dhkin.ik.srs`).

        ``T`` of another array library than NumPy (PyTorch, JAX, CuPy) gives every
        closed-form branch with masks in that library, differentiable
        (:func:`dhkin.xp.ik`), or with ``method="numeric"`` (and by ``"auto"`` for a
        robot without a closed form) one solution per pose of the batched numerical IK
        (:func:`dhkin.xp.ik_numeric`, which takes ``tol``, ``orientation_tol``,
        ``iterations``, ``restarts`` and ``seed``).
        """
        if type(T) is np.ndarray:
            if method == "auto" and pose_tol is None and fixed is None and arm_angle is None \
                    and not options:  # the common call: one pose, a compiled closed form
                one = (_IK_ONE or _ik_one())(  # with limits: for IKResult.outside_limits,
                    self, T, q_near, limits,     # as below
                    (self, method, None, None, options) if limits else None)
                if one is None and self.n == 6:  # a calibrated arm (issue 14)
                    one = _ik_calibrated()(self, T, q_near, limits)
                    if one is not None and limits:
                        one.__dict__["asked"] = (self, method, None, None, options)
                if one is not None:
                    return one
            elif arm_angle is not None and method == "auto" and pose_tol is None \
                    and fixed is None and not options:  # issue 18: one pose at an arm angle
                one = (_SRS_ONE or _srs_one())(  # with limits: for IKResult.outside_limits
                    self, T, arm_angle, q_near, limits,
                    (self, method, None, arm_angle, options) if limits else None)
                if one is not None:
                    return one
        elif _xp.handles(T):  # PyTorch, JAX, CuPy: issue 21
            unsupported = {"pose_tol": pose_tol, "fixed": fixed, "arm_angle": arm_angle}
            found: IKResult | IKBatchResult = _xp._robot_ik(self, T, q_near, limits, method,
                                                            unsupported, options)
            return found
        result = _ik_solve()(self, T, q_near, limits, method, pose_tol=pose_tol, fixed=fixed,
                             arm_angle=arm_angle, **options)
        object.__setattr__(result, "revolute", self._revolute)  # for result.nearest
        if limits:  # issue 14: for IKResult.outside_limits, counted when it is read
            object.__setattr__(result, "asked", (self, method, fixed, arm_angle, options))
        return result

    def ik_path(
        self,
        poses: npt.ArrayLike,
        q_start: npt.ArrayLike | None = None,
        max_step: float | None = None,
        weights: npt.ArrayLike | None = None,
        **options: Any,
    ) -> PathResult:
        """The joint path through ``poses`` (N, 4, 4) of least joint motion, over every IK
        solution of every waypoint, with its breaks; see :func:`dhkin.ik.path.solve`.

        ``q_start``: where the arm starts (None: free); ``max_step``: the largest step
        that is not a break (weighted L∞, :data:`dhkin.ik.path.DEFAULT_MAX_STEP`);
        ``weights``: per joint. Options: ``norm``, ``branch``, ``limits``, ``method``.
        """
        from dhkin.ik.path import solve

        return solve(self, poses, q_start, max_step, weights, **options)

    def reachable(self, T: npt.ArrayLike, **options: Any) -> Reachability:
        """Which poses ``T`` (..., 4, 4) the arm reaches: ``np.asarray(result)`` is the
        (...) bool mask, ``result.reason`` says why not; see :func:`dhkin.ik.reach.reachable`.
        """
        from dhkin.ik.reach import reachable

        return reachable(self, T, **options)

    def ik_family(self, T: npt.ArrayLike, **options: Any) -> IKFamily:
        """The self-motion of a redundant arm at the pose ``T``: every branch as a curve
        q(ψ); see :func:`dhkin.ik.family.ik_family`."""
        from dhkin.ik.family import ik_family

        return ik_family(self, T, **options)

    def to_urdf(self, path: str | os.PathLike[str] | None = None) -> str:
        """This robot as URDF text, also written to ``path`` if given (dhkin.urdf.to_urdf)."""
        from dhkin.urdf import to_urdf

        return to_urdf(self, path)

    @classmethod
    def from_rtb(cls, dhrobot: Any) -> Robot:
        """A robot from a roboticstoolbox-python ``DHRobot``; see :mod:`dhkin.interop`."""
        from dhkin.interop import robot_from_rtb

        return robot_from_rtb(dhrobot)

    def to_rtb(self) -> Any:
        """This robot as a roboticstoolbox-python ``DHRobot``; see :mod:`dhkin.interop`."""
        from dhkin.interop import robot_to_rtb

        return robot_to_rtb(self)

    def to_pinocchio(self) -> Any:
        """This robot as a Pinocchio ``Model`` with a ``"tool"`` frame; see :mod:`dhkin.interop`."""
        from dhkin.interop import robot_to_pinocchio

        return robot_to_pinocchio(self)

    def _repr_html_(self) -> str:
        """The DH table as an HTML table, and the IK plan under it, for Jupyter."""
        from dhkin._html import ik_plan, robot_table

        return robot_table(self) + ik_plan(self)

    # ------------------------------------------------------------------ helpers

    def _check_index(self, index: Any, first: int, name: str) -> int:
        if isinstance(index, bool) or not isinstance(index, (int, np.integer)):
            raise DHKinError(f"`{name}` must be an integer, got {index!r}.")
        if not first <= index <= self.n:
            what = "joint" if first == 1 else "frame"
            raise DHKinError(f"`{name}` must be a {what} number in {first}..{self.n}, got {index}.")
        return int(index)

    def replace(self, **changes: Any) -> Robot:
        """A copy with some fields changed (``joints``, ``base``, ``tool``, ``name``, ...)."""
        fields: dict[str, Any] = {
            "joints": self.joints,
            "convention": self.convention,
            "base": self.base,
            "tool": self.tool,
            "name": self.name,
        }
        unknown = set(changes) - set(fields)
        if unknown:
            raise DHKinError(f"unknown Robot field(s): {', '.join(sorted(unknown))}.")
        fields.update(changes)
        return Robot(**fields)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Robot):
            return NotImplemented
        return (
            self.joints == other.joints
            and self.convention == other.convention
            and np.array_equal(self.base, other.base)
            and np.array_equal(self.tool, other.tool)
            and self.name == other.name
        )

    def __hash__(self) -> int:
        return hash(
            (self.joints, self.convention, self.base.tobytes(), self.tool.tobytes(), self.name)
        )

    def __repr__(self) -> str:
        joints = ",\n    ".join(repr(joint) for joint in self.joints)
        parts = [f"[\n    {joints},\n]", f"convention={str(self.convention)!r}"]
        for label in ("base", "tool"):
            frame = getattr(self, label)
            if not np.array_equal(frame, np.eye(4)):
                parts.append(f"{label}={frame.tolist()!r}")
        if self.name:
            parts.append(f"name={self.name!r}")
        return f"Robot({', '.join(parts)})"


_FLOAT64 = np.dtype(np.float64)


def pose_and_jacobian(robot: Robot, q: npt.ArrayLike) -> tuple[FloatArray, FloatArray]:
    r"""Tool pose ``(..., 4, 4)`` and geometric Jacobian ``(..., 6, n)`` from one ``fk_all``.

    The Jacobian of the seed's eqs. (3.8)–(3.9) in the world frame, rows ``[v; ω]``:
    column i is :math:`[z \times (o_e - o);\ z]` for a revolute joint and
    :math:`[z;\ 0]` for a prismatic one, with :math:`z, o` the axis and origin of
    frame i-1 (standard DH) or frame i (modified DH: the frame that joint i moves),
    and :math:`o_e` the origin of the tool pose :math:`T = {}^{world}T_n\,\text{tool}`.
    The formula is the array-API one of :mod:`dhkin.xp` (``dhkin.xp._jacobian``) with
    ``xp = numpy``, on the frames of :meth:`Robot.fk_all` (compiled where that is):
    :meth:`Robot.jacobian` and the solvers' Newton steps use it.

    Parameters
    ----------
    robot : Robot
    q : (..., n) array_like
        Joint values [rad or m].

    Returns
    -------
    T : (..., 4, 4) ndarray
        The tool pose in the world (equal to ``robot.fk(q)`` to rounding).
    J : (..., 6, n) ndarray

    Examples
    --------
    >>> arm = Robot.from_table([(1.0, 0, 0, 0), (1.0, 0, 0, 0)], joints="RR")
    >>> T, J = pose_and_jacobian(arm, [0.0, np.pi / 2])
    >>> J[:2].round(12).tolist()
    [[-1.0, -1.0], [1.0, 0.0]]
    """
    frames = robot.fk_all(q)
    pose = frames[..., -1, :, :] @ robot.tool
    axes_frames = (
        frames[..., 1:, :, :] if robot.convention is Convention.MODIFIED else frames[..., :-1, :, :]
    )
    z = [axes_frames[..., k, 2] for k in range(3)]  # each (..., n)
    o = [axes_frames[..., k, 3] for k in range(3)]
    tip = [pose[..., k, 3:4] for k in range(3)]
    revolute = np.array([kind == "R" for kind in robot.kinds])
    return pose, _xp._jacobian(np, z, o, tip, revolute)


@cache
def _ik_solve() -> Any:
    """:func:`dhkin.ik.solve`, imported on first use: ``dhkin.ik`` comes after this module
    (STYLE.md's import order), and an import statement in :meth:`Robot.ik` costs 2 µs of
    its one-pose call."""
    from dhkin.ik import solve  # type: ignore[attr-defined,unused-ignore]

    return solve


def _ik_one() -> Any:
    """:func:`dhkin.ik.closed_form.solve_one`, imported on first use (as :func:`_ik_solve`)
    and kept in :data:`_IK_ONE`."""
    global _IK_ONE
    from dhkin.ik.closed_form import solve_one

    _IK_ONE = solve_one
    return solve_one


_IK_ONE: Any = None


def _srs_one() -> Any:
    """:func:`dhkin.ik.srs.solve_one`, imported on first use (as :func:`_ik_one`) and kept
    in :data:`_SRS_ONE`."""
    global _SRS_ONE
    from dhkin.ik.srs import solve_one

    _SRS_ONE = solve_one
    return solve_one


_SRS_ONE: Any = None


@cache
def _ik_calibrated() -> Any:
    """:func:`dhkin.ik.calibrated.solve_one`, imported on first use (as :func:`_ik_solve`)."""
    from dhkin.ik.calibrated import solve_one

    return solve_one


def _kernels_input(q: Any, n: int) -> FloatArray:
    """``q`` as a float64 array with last axis n; finiteness is checked by the kernel."""
    if not (type(q) is np.ndarray and q.dtype == np.float64):
        q = as_float_array(q, "q")  # refuses complex and masked values, naming q
    if q.ndim == 0 or q.shape[-1] != n:
        return as_joint_values(q, n)  # raises with the message
    return q


def _kinds_of(joints: Any, n: int) -> str:
    """The joint letters of ``from_table``: a string or a sequence of one-letter strings."""
    if isinstance(joints, str):
        kinds = joints.upper() if joints else "R" * n
    elif isinstance(joints, Sequence) and all(isinstance(kind, str) for kind in joints):
        kinds = "".join(joints).upper()
    else:
        raise RobotDefinitionError(
            f"`joints` must be a string of 'R'/'P' letters, one per row, got {joints!r}.",
            field="joints",
        )
    if len(kinds) != n:
        raise RobotDefinitionError(
            f"`joints` must have one letter per row ({n} rows), got {joints!r}.",
            field="joints",
        )
    return kinds


def _per_joint(values: Any, n: int, name: str) -> list[Any]:
    if values is None:
        return [None] * n
    if isinstance(values, (str, bytes)) or not isinstance(values, Iterable):
        raise RobotDefinitionError(
            f"`{name}` must be a sequence with one entry per joint ({n}), got {values!r}.",
            field=name,
        )
    values = list(values)
    if len(values) != n:
        raise RobotDefinitionError(
            f"`{name}` must have one entry per joint ({n}), got {len(values)}.", field=name
        )
    return values
