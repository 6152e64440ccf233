r"""Raghavan–Roth elimination for the general 6-joint chain, as an eigenproblem.

The loop-closure equation :math:`A_1 \cdots A_6 = H` (seed 4.1–4.2) is closed
into a loop of six DH links whose product is the identity: the constant
:math:`X_6 H^{-1}` (with :math:`A_6 = Z_6 X_6`, :math:`X_6 = T_x(a_6) R_x(\alpha_6)`)
is a rigid transform between the axes of joints 6 and 1, which DH parameters
plus a rotation and a slide along axis 1 express exactly; those fold into the
constants of links 6 and 1. Any cyclic relabelling ``j1 .. j6`` of that loop gives

.. math:: A_{j_3} A_{j_4} A_{j_5} = A_{j_2}^{-1} A_{j_1}^{-1} A_{j_6}^{-1},

whose third and fourth columns (the vectors :math:`l` and :math:`p`) do not
depend on the free joint :math:`j_6`. With the products :math:`p\cdot p`,
:math:`p\cdot l`, :math:`p\times l` and :math:`(p\cdot p) l - 2 (p\cdot l) p`
they give Raghavan and Roth's 14 equations [1]_; each side is multilinear in
(1, cos, sin) of each revolute joint and quadratic in each prismatic joint.
The coefficients are computed numerically, per pose, by sampling each side on
a 3-point grid per joint (exact, since the functions lie in that span).

The right side's eight non-constant monomials are eliminated with the left
null space of their 14×8 coefficient matrix (an SVD), leaving six equations in
the monomials of :math:`j_4, j_5` with coefficients quadratic in the hidden
joint :math:`j_3`'s half-angle tangent. Multiplied by :math:`x_4` they become
Manocha and Canny's 12×12 quadratic matrix polynomial [2]_, solved as a 24×24
companion eigenproblem after a real Möbius change of the hidden variable that
makes its leading coefficient well conditioned. The other joints follow from
the null vectors of the 12×12 matrix at each root (roots shared by several
solutions, with a larger null space, are split by a small eigenproblem of the
shift structure of the monomials), the least-squares
solution of the eliminated system and one atan2 for the free joint.

Special cases. A prismatic dialytic joint may enter with degree 1 only; the
six equations are then square already (6 monomials) or are projected onto 4.
Some geometries (two or more prismatic joints, and some relabellings of special
arms) make the matrix polynomial singular for every hidden value; its rank is
then completed by a random perturbation of the missing rank, which keeps the
true eigenvalues [3]_, and the monomial vectors are found in the larger null
space by the same shift eigenproblem. Spurious candidates fail the polish.

References
----------
.. [1] M. Raghavan and B. Roth, "Inverse kinematics of the general 6R manipulator
   and related linkages", ASME J. Mechanical Design 115(3), 502–508, 1993.
.. [2] D. Manocha and J. F. Canny, "Efficient inverse kinematics for general 6R
   manipulators", IEEE Trans. Robotics and Automation 10(5), 648–657, 1994.
.. [3] M. E. Hochstenbach, C. Mehl and B. Plestenjak, "Solving singular generalized
   eigenvalue problems by a rank-completing perturbation", SIAM J. Matrix Analysis
   and Applications 40(3), 1022–1046, 2019.
"""

from __future__ import annotations

from functools import lru_cache
from typing import Any, NamedTuple

import numpy as np
import numpy.typing as npt

from dhkin.ik.general6r import compiled as _rr_kernels
from dhkin.joints import dh_transform
from dhkin.transforms import inverse

__all__ = ["LoopLinks", "StandardChain", "candidates", "closed_loop", "closing", "deficiency",
           "eliminate", "loop_of_closing", "shift_quality"]

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]

IMAGINARY_TOL = 1e-4
"""Largest imaginary part [rad, or m per unit of scale] of a root still tried as real."""
WIDE_NULL = 4
"""Null vectors searched at a root that several solutions share (null space of dimension 2-4)."""
PLANE_TOL = 1e-6
"""Size of the part of one inverse-iteration vector orthogonal to the other that counts."""
DOUBLE_NULL_TOL = 1e-7
"""Relative singular value below which the null space of the 12×12 matrix is 2-dimensional."""
MOBIUS_ANGLES = np.array([0.3517, 1.1093, 1.9370, 2.6511])
"""Candidate Möbius rotations ψ of the hidden variable; the best conditioned one is used."""
GOOD_CONDITION = 1e6
"""Condition of the leading coefficient accepted without trying other Möbius rotations."""
DIALYTIC_SHIFT = 0.6180
"""Angle [rad] by which revolute dialytic joints are measured, so that x = ∞ is no common angle."""

# Sample points and the matrices that turn samples into coefficients -------------------
_ANGLES = np.arange(3) * (2.0 * np.pi / 3.0)
_TRIG_FROM_SAMPLES = np.linalg.inv(
    np.stack([np.ones(3), np.cos(_ANGLES), np.sin(_ANGLES)], axis=-1)
)  # (1, cos, sin) coefficients from values at the three angles
_HALF_ANGLE = np.array([[1.0, 1.0, 0.0], [0.0, 0.0, 2.0], [1.0, -1.0, 0.0]])
# (1 + x²)(k0 + kc cos + ks sin) = (k0 + kc) + 2 ks x + (k0 - kc) x², x = tan(θ/2)
_POLY_FROM_TRIG_SAMPLES = _HALF_ANGLE @ _TRIG_FROM_SAMPLES
_SLIDES = np.array([-1.0, 0.0, 1.0])
_POLY_FROM_SLIDE_SAMPLES = np.linalg.inv(np.vander(_SLIDES, 3, increasing=True))
_WEIGHT = {False: np.array([1.0, 0.0, 1.0]), True: np.array([1.0, 0.0, 0.0])}
# the factor (1 + x²) of a revolute joint, 1 for a prismatic one, in powers of x


class StandardChain(NamedTuple):
    """A 6-joint chain in standard DH: ``base @ A_1(q_1) ... A_6(q_6)`` (3.10).

    ``theta`` and ``d`` are the values at q = 0 (offsets included); ``prismatic``
    says which of them q adds to.
    """

    a: FloatArray
    alpha: FloatArray
    d: FloatArray
    theta: FloatArray
    prismatic: BoolArray
    base: FloatArray


class LoopLinks(NamedTuple):
    """Six DH links per pose, ``(N, 6)`` each, whose product is the identity at a solution."""

    a: FloatArray
    alpha: FloatArray
    d: FloatArray
    theta: FloatArray


def closed_loop(chain: StandardChain, H: FloatArray) -> LoopLinks:
    r"""The loop links of ``A_1 ... A_6 = H`` (H: (N, 4, 4), base removed).

    :math:`K = X_6 H^{-1} = R_z(\gamma) T_z(\delta_6) T_x(a) R_x(\alpha) R_z(\beta) T_z(\delta_1)`
    from the common normal of axis 6 (z of K's left frame) and axis 1 (z of its right frame).
    """
    return loop_of_closing(chain, closing(chain) @ inverse(H))


def closing(chain: StandardChain) -> FloatArray:
    r""":math:`X_6 = T_x(a_6) R_x(\alpha_6)`, the constant end of link 6."""
    return dh_transform(chain.a[5], chain.alpha[5], 0.0, 0.0)


def loop_of_closing(chain: StandardChain, K: FloatArray) -> LoopLinks:
    r"""The loop links of :func:`closed_loop` from :math:`K = X_6 H^{-1}` (N, 4, 4)."""
    compiled = _rr_kernels.loop_links(K, chain.a, chain.alpha, chain.d, chain.theta)
    if compiled is not None:
        return LoopLinks(*compiled)
    N = K.shape[0]
    x_right, z, o = K[:, :3, 0], K[:, :3, 2], K[:, :3, 3]
    size = np.hypot(z[:, 0], z[:, 1])  # |e3 × z|: sine of the twist
    parallel = size < 1e-12
    radial = np.hypot(o[:, 0], o[:, 1])
    # x along the common normal e3 × z, or (parallel axes) towards axis 1, or e1
    x = np.stack([-z[:, 1], z[:, 0], np.zeros(N)], axis=-1) / np.where(parallel, 1.0, size)[:, None]
    toward = np.stack([o[:, 0], o[:, 1], np.zeros(N)], axis=-1) / np.where(
        radial > 1e-12, radial, 1.0)[:, None]
    toward[radial <= 1e-12] = (1.0, 0.0, 0.0)
    x = np.where(parallel[:, None], toward, x)
    oz = np.sum(o * z, axis=-1)
    # feet of the common normal: (0, 0, δ) on axis 6 and o + u z on axis 1
    delta = np.where(parallel, 0.0, (o[:, 2] - z[:, 2] * oz) / np.where(parallel, 1.0, size**2))
    u = delta * z[:, 2] - oz
    length = np.sum(o * x, axis=-1)
    twist = np.arctan2(size, z[:, 2])
    gamma = np.arctan2(x[:, 1], x[:, 0])
    z_cross_x = np.stack([z[:, 1] * x[:, 2] - z[:, 2] * x[:, 1],
                          z[:, 2] * x[:, 0] - z[:, 0] * x[:, 2],
                          z[:, 0] * x[:, 1] - z[:, 1] * x[:, 0]], axis=-1)  # z × x
    beta = np.arctan2(np.sum(x_right * z_cross_x, axis=-1), np.sum(x_right * x, axis=-1))
    a = np.broadcast_to(chain.a, (N, 6)).copy()
    alpha = np.broadcast_to(chain.alpha, (N, 6)).copy()
    d = np.broadcast_to(chain.d, (N, 6)).copy()
    theta = np.broadcast_to(chain.theta, (N, 6)).copy()
    a[:, 5], alpha[:, 5] = length, twist
    d[:, 5] += delta
    theta[:, 5] += gamma
    d[:, 0] -= u
    theta[:, 0] += beta
    return LoopLinks(a, alpha, d, theta)


def _fourteen(l: FloatArray, p: FloatArray) -> FloatArray:
    """Raghavan and Roth's 14 quantities of (l, p) (..., 3).

    p, l, p·p, p·l, p×l and (p·p) l − 2 (p·l) p.
    """
    pp = np.sum(p * p, axis=-1, keepdims=True)
    pl = np.sum(p * l, axis=-1, keepdims=True)
    p1, p2, p3 = p[..., 0:1], p[..., 1:2], p[..., 2:3]
    l1, l2, l3 = l[..., 0:1], l[..., 1:2], l[..., 2:3]
    return np.concatenate([p, l, pp, pl, p2 * l3 - p3 * l2, p3 * l1 - p1 * l3, p1 * l2 - p2 * l1,
                           pp * l - 2.0 * pl * p], axis=-1)


def _samples(prismatic: bool, shift: float) -> FloatArray:
    return np.asarray(_SLIDES if prismatic else _ANGLES + shift, dtype=float)


@lru_cache(maxsize=8)
def _right_samples(prismatic1: bool, prismatic2: bool) -> FloatArray:
    """The samples (3, 3) of joints j1, j2 of the right side (j6 at 0), read-only."""
    samples = np.stack([_samples(prismatic1, 0.0), _samples(prismatic2, 0.0), np.zeros(3)])
    samples.setflags(write=False)
    return samples


class _Elimination(NamedTuple):
    order: tuple[int, ...]  # loop joints j1 .. j6
    M: FloatArray  # (N, 3, S, S): powers 0, 1, 2 of the hidden variable; S = 12 usually
    grid: tuple[int, int]  # the S monomials x4^i x5^j as a grid (i, j)
    b0: FloatArray  # (N, 14) constant column of the right side
    pinv: FloatArray  # (N, 8, 14) pseudo-inverse of the right side's other 8 columns
    right_cond: FloatArray  # (N,) condition of those 8 columns
    dialytic_shift: tuple[float, float]
    lead_cond: FloatArray | None = None  # (N,) best leading condition, where already known


def _links(loop: LoopLinks, prismatic: BoolArray, joints: tuple[int, ...],
           values: FloatArray) -> FloatArray:
    """A_j of several loop joints in one call: ``values`` (K, L, ...) → (K, L, ..., 4, 4).

    Row k of ``values`` belongs to pose k of ``loop``; joint ``joints[l]`` takes
    ``values[:, l]``.
    """
    index = list(joints)
    extra = (1,) * (values.ndim - 2)
    a, alpha, d, theta = (field[:, index].reshape(*field.shape[:1], len(index), *extra)
                          for field in loop)
    slide = prismatic[index].reshape(len(index), *extra)
    return dh_transform(a, alpha, d + np.where(slide, values, 0.0),
                        theta + np.where(slide, 0.0, values))


@lru_cache(maxsize=64)
def _basis(left: tuple[bool, ...], right: tuple[bool, ...]) -> tuple[
        FloatArray, FloatArray, FloatArray]:
    """Coefficients-from-samples matrices of both sides (27×27, 9×9) and the weight (27,)."""
    Q = [_POLY_FROM_SLIDE_SAMPLES if slide else _POLY_FROM_TRIG_SAMPLES for slide in left]
    R = [_POLY_FROM_SLIDE_SAMPLES if slide else _TRIG_FROM_SAMPLES for slide in right]
    weight = np.einsum("a,b,c->abc", *(_WEIGHT[slide] for slide in left)).reshape(27)
    left_map: FloatArray = np.asarray(np.kron(np.kron(Q[0], Q[1]), Q[2]), dtype=float)
    right_map: FloatArray = np.asarray(np.kron(R[0], R[1]), dtype=float)
    return left_map, right_map, np.asarray(weight, dtype=float)


def _left_tensor(loop: LoopLinks, prismatic: BoolArray, joints: tuple[int, int, int],
                 shifts: tuple[float, float], Q_left: FloatArray) -> FloatArray:
    """Coefficients (N, 14, 27) of the left side in the monomials x3^a x4^b x5^c."""
    slides = tuple(bool(prismatic[j]) for j in joints)
    samples = np.stack([_samples(slides[0], 0.0), _samples(slides[1], shifts[0]),
                        _samples(slides[2], shifts[1])])
    N = loop.a.shape[0]
    f_left = _rr_kernels.left_side(np.stack(loop), prismatic, joints, samples)
    if f_left is None:
        A = _links(loop, prismatic, joints, np.broadcast_to(samples, (N, 3, 3)))
        left = A[:, 0, :, None, None] @ A[:, 1, None, :, None] @ A[:, 2, None, None, :]
        f_left = _fourteen(left[..., :3, 2], left[..., :3, 3]).reshape(N, 27, 14)
    return np.swapaxes(Q_left @ f_left, -1, -2)


@lru_cache(maxsize=256)
def _constant_left_tensor(key: tuple[Any, ...]) -> FloatArray:
    """:func:`_left_tensor` of three links whose constants do not depend on the pose."""
    constants, slides, shifts = key
    loop = LoopLinks(*(np.array([values]) for values in constants))
    Q_left = _basis(slides, (False, False))[0]
    tensor = _left_tensor(loop, np.array(slides), (0, 1, 2), shifts, Q_left)[0]
    tensor.setflags(write=False)
    return tensor


class _Sides(NamedTuple):
    """Both sides of a cyclic relabelling, sampled: what the elimination starts from."""

    order: tuple[int, ...]  # loop joints j1 .. j6
    slides: tuple[bool, ...]  # which of j1 .. j6 are prismatic
    shifts: tuple[float, float]  # the dialytic joints' angle shifts
    L: FloatArray  # (1 or N, 14, 27): the left side's coefficients (1: the same for every pose)
    f_right: FloatArray  # (N, 9, 14): the right side's 14 quantities on its 3×3 grid
    Q_right: FloatArray  # (9, 9): the right side's coefficients from its samples
    weight: FloatArray  # (27,): the factor (1 + x²) of each revolute left joint


def _sides(loop: LoopLinks, prismatic: BoolArray, shift: int) -> _Sides:
    """The sampled sides of the relabelling that hides joint ``shift + 3``."""
    order = tuple((shift + i) % 6 for i in range(6))
    j1, j2, j3, j4, j5, j6 = order
    N = loop.a.shape[0]
    slides = tuple(bool(prismatic[j]) for j in order)
    shifts = (0.0 if slides[3] else DIALYTIC_SHIFT, 0.0 if slides[4] else DIALYTIC_SHIFT)
    Q_left, Q_right, weight = _basis(slides[2:5], slides[:2])
    # left side A_j3 A_j4 A_j5 on the 3×3×3 grid; links 1 and 6 carry the pose
    if {j3, j4, j5} & {0, 5}:
        L = _left_tensor(loop, prismatic, (j3, j4, j5), shifts, Q_left)
    else:  # the same for every pose: computed once per chain
        constants = tuple(tuple(float(field[0, j]) for j in (j3, j4, j5)) for field in loop)
        key = (constants, slides[2:5], shifts)
        L = _constant_left_tensor(key)[None]
    # right side A_j2^{-1} A_j1^{-1} A_j6^{-1} on the 3×3 grid
    samples = _right_samples(slides[0], slides[1])
    f_right = _rr_kernels.right_side(np.stack(loop), prismatic, order, samples)
    if f_right is None:
        A = inverse(_links(loop, prismatic, (j1, j2, j6), np.broadcast_to(samples, (N, 3, 3))))
        right = A[:, 1, None, :] @ A[:, 0, :, None] @ A[:, 2, None, None, 0]
        f_right = _fourteen(right[..., :3, 2], right[..., :3, 3]).reshape(N, 9, 14)
    return _Sides(order, slides, shifts, L, f_right, Q_right, weight)


def _eliminate(loop: LoopLinks, prismatic: BoolArray, shift: int) -> _Elimination:
    """Form the 12×12 matrix polynomial of the cyclic relabelling that hides joint ``shift + 3``."""
    order, slides, shifts, L, f_right, Q_right, weight = _sides(loop, prismatic, shift)
    N = loop.a.shape[0]
    B = np.swapaxes(Q_right @ f_right, -1, -2)  # (N, 14, 9): monomials of j1 (a) × j2 (b)
    b0, others = B[:, :, 0], B[:, :, 1:]
    U, sigma, Vt = np.linalg.svd(others)
    null = np.swapaxes(U[:, :, 8:], -1, -2)  # (N, 6, 14) left null space
    tiny = sigma <= 1e-14 * sigma[:, :1]
    inverse_sigma = np.where(tiny, 0.0, 1.0 / np.where(tiny, 1.0, sigma))
    pinv = np.swapaxes(Vt, -1, -2) @ (inverse_sigma[..., None] * np.swapaxes(U[:, :, :8], -1, -2))
    right_cond = sigma[:, 0] / np.maximum(sigma[:, -1], 1e-300)
    Sigma = null @ (L - b0[:, :, None] * weight)  # (N, 6, 27)
    Sigma = Sigma.reshape(N, 6, 3, 3, 3).transpose(0, 2, 1, 3, 4)  # (N, power of x3, 6, b, c)
    M, grid = _dialytic(Sigma, slides[3], slides[4])
    return _Elimination(order, M, grid, b0, pinv, right_cond, shifts)


def _pencil_roots(loop: LoopLinks, prismatic: BoolArray, shift: int, roots: bool = True) -> tuple[
        _Elimination, FloatArray, BoolArray, FloatArray] | None:
    """:func:`_eliminate` and :func:`_hidden_roots` compiled in one loop over the poses, with
    the spurious roots tan(θ/2) = ±i deflated before the eigenproblem
    (:func:`dhkin.ik.general6r.pencil.pencil`); None without numba or where a dialytic
    joint is prismatic (the NumPy forms then run)."""
    if _rr_kernels.running() is None:
        return None
    order = tuple((shift + i) % 6 for i in range(6))
    if prismatic[order[3]] or prismatic[order[4]]:
        return None
    from dhkin.ik.general6r.pencil import pencil

    sides = _sides(loop, prismatic, shift)
    out = pencil(sides.L, sides.f_right, sides.Q_right, sides.weight, bool(prismatic[order[2]]),
                 MOBIUS_ANGLES, GOOD_CONDITION, IMAGINARY_TOL, roots)
    if out is None:
        return None
    M, b0, pinv, right_cond, cond, hidden, real = out
    elimination = _Elimination(order, M, (4, 3), b0, pinv, right_cond, sides.shifts)
    return elimination, hidden, real, cond


def eliminate(loop: LoopLinks, prismatic: BoolArray, shift: int) -> _Elimination:
    """The elimination of the relabelling ``shift`` (its matrix polynomial and right side),
    to share between :func:`deficiency` and :func:`shift_quality`; compiled where
    :func:`_pencil_roots` is (with its leading condition then), without the roots."""
    compiled = _pencil_roots(loop, prismatic, shift, roots=False)
    if compiled is not None:
        elimination, _, _, cond = compiled
        return elimination._replace(lead_cond=cond)
    return _eliminate(loop, prismatic, shift)


def _dialytic(Sigma: FloatArray, slide4: bool, slide5: bool) -> tuple[
        FloatArray, tuple[int, int]]:
    """Square matrix polynomial from the six equations ``Sigma`` (N, 3, 6, 3, 3).

    With both dialytic joints of degree 2 the equations times :math:`x_4` join
    them: 12 equations in the 12 monomials :math:`x_4^{0..3} x_5^{0..2}`. A
    prismatic joint may enter with degree 1 only (the batch decides): then the six
    equations are already square (6 monomials), or are projected onto 4.
    """
    N = Sigma.shape[0]
    scale = np.abs(Sigma).max(initial=0.0)
    used4 = np.abs(Sigma).max(axis=(0, 1, 2, 4)) > 1e-13 * scale
    used5 = np.abs(Sigma).max(axis=(0, 1, 2, 3)) > 1e-13 * scale
    degree4 = 1 if slide4 and not used4[2] else 2
    degree5 = 1 if slide5 and not used5[2] else 2
    Sigma = Sigma[:, :, :, :degree4 + 1, :degree5 + 1]
    monomials = (degree4 + 1) * (degree5 + 1)
    if monomials == 9:
        M = np.zeros((N, 3, 12, 4, 3))
        M[:, :, :6, :3, :] = Sigma
        M[:, :, 6:, 1:, :] = Sigma
        return M.reshape(N, 3, 12, 12), (4, 3)
    flat = Sigma.reshape(N, 3, 6, monomials)
    if monomials == 4:
        flat = _PROJECT_SIX_TO_FOUR @ flat
    return flat, (degree4 + 1, degree5 + 1)


_PROJECT_SIX_TO_FOUR = np.linalg.qr(np.random.default_rng(6).normal(size=(6, 4)))[0].T


def _mobius(M: FloatArray, psi: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Coefficients of M((c y + s)/(c − s y)) · (c − s y)², with c, s = cos ψ, sin ψ."""
    c, s = np.cos(psi)[..., None, None], np.sin(psi)[..., None, None]
    M0, M1, M2 = M[:, 0], M[:, 1], M[:, 2]
    if psi.ndim == 2:
        M0, M1, M2 = M0[:, None], M1[:, None], M2[:, None]
    lead = s * s * M0 - c * s * M1 + c * c * M2
    middle = -2.0 * s * c * M0 + (c * c - s * s) * M1 + 2.0 * c * s * M2
    constant = c * c * M0 + s * c * M1 + s * s * M2
    return constant, middle, lead


def shift_quality(loop: LoopLinks, prismatic: BoolArray, shift: int,
                  missing: int = 0, elimination: _Elimination | None = None) -> tuple[
                      FloatArray, FloatArray]:
    """Condition of the best leading coefficient and of the eliminated block, per pose ``(N,)``.

    ``elimination``: that of ``loop`` and ``shift`` where already formed (:func:`eliminate`).
    """
    if elimination is None:
        elimination = _eliminate(loop, prismatic, shift)
    if not missing and elimination.lead_cond is not None:
        return elimination.lead_cond, elimination.right_cond
    if missing:
        elimination = elimination._replace(M=_complete_rank(elimination.M, missing))
    return _leading_condition(elimination)[0], elimination.right_cond


def _leading_condition(elimination: _Elimination) -> tuple[FloatArray, FloatArray]:
    """The Möbius rotation ψ per pose with the best conditioned leading coefficient.

    The first of :data:`MOBIUS_ANGLES` is kept where its condition is below
    :data:`GOOD_CONDITION`; the others are tried only for the remaining poses.
    """
    M = elimination.M
    N = M.shape[0]
    psi = np.full(N, MOBIUS_ANGLES[0])
    sigma = np.linalg.svd(_mobius(M, psi)[2], compute_uv=False)
    cond = np.where(sigma[:, 0] > 0, sigma[:, 0] / np.maximum(sigma[:, -1], 1e-300), np.inf)
    retry = np.nonzero(~(cond < GOOD_CONDITION))[0]
    if retry.size:
        others = np.broadcast_to(MOBIUS_ANGLES[1:], (retry.size, MOBIUS_ANGLES.size - 1))
        sigma = np.linalg.svd(_mobius(M[retry], others)[2], compute_uv=False)
        alternative = sigma[..., 0] / np.maximum(sigma[..., -1], 1e-300)
        best = np.argmin(alternative, axis=1)
        better = alternative[np.arange(retry.size), best] < cond[retry]
        cond[retry[better]] = alternative[np.arange(retry.size), best][better]
        psi[retry[better]] = MOBIUS_ANGLES[1:][best[better]]
    return cond, psi


def _hidden_roots(elimination: _Elimination, hidden_prismatic: bool) -> tuple[
        FloatArray, BoolArray, FloatArray]:
    """Real roots of det M = 0 in the hidden joint's value, ``(N, 24)`` with a mask."""
    cond, psi = _leading_condition(elimination)
    constant, middle, lead = _mobius(elimination.M, psi)
    N, size = constant.shape[0], constant.shape[-1]
    companion = np.zeros((N, 2 * size, 2 * size))
    companion[:, :size, size:] = np.eye(size)
    hopeless = ~(cond < 1e15)  # a structurally singular pencil: no roots from this elimination
    lead = np.where(hopeless[:, None, None], np.eye(size), lead)
    companion[:, size:, :] = -np.linalg.solve(lead, np.concatenate([constant, middle], axis=-1))
    companion[hopeless] = 0.0
    y = np.linalg.eigvals(companion)
    if hidden_prismatic:
        c, s = np.cos(psi)[:, None], np.sin(psi)[:, None]
        denominator = c - s * y
        ok = np.abs(denominator) > 1e-12
        value = (c * y + s) / np.where(ok, denominator, 1.0)
        real = ok & (np.abs(value.imag) < IMAGINARY_TOL)
    else:
        with np.errstate(divide="ignore", invalid="ignore"):  # y = ±i: the spurious roots
            value = 2.0 * np.arctan(y) + 2.0 * psi[:, None]
        real = np.abs(value.imag) < IMAGINARY_TOL
    real &= ~hopeless[:, None] & np.isfinite(value.real)
    return np.where(real, value.real, 0.0), real, cond


def _ratio(low: npt.NDArray[Any], high: npt.NDArray[Any]) -> npt.NDArray[Any]:
    """Least-squares x with high ≈ x · low over the last axis (real or complex)."""
    norm = np.maximum(np.sum(np.abs(low) ** 2, axis=-1), 1e-300)
    return np.sum(np.conj(low) * high, axis=-1) / norm


def _shift_eigen(N: npt.NDArray[np.complex128], low: slice, high: slice, axis: int) -> tuple[
        npt.NDArray[np.complex128], npt.NDArray[np.complex128]]:
    """Eigenpairs of the r×r problem high·c = x low·c on the null-space basis N (K, g4, g5, r)."""
    index_low: list[slice] = [slice(None)] * 4
    index_high: list[slice] = [slice(None)] * 4
    index_low[axis], index_high[axis] = low, high
    K = N.shape[0]
    r = N.shape[-1]
    A = N[tuple(index_low)].reshape(K, -1, r)
    B = N[tuple(index_high)].reshape(K, -1, r)
    G = np.linalg.pinv(A) @ B
    values, vectors = np.linalg.eig(G)
    return values, vectors


def _angle_from_tangent(x: npt.NDArray[Any], prismatic: bool, shift: float) -> FloatArray:
    return x.real if prismatic else 2.0 * np.arctan(x.real) + shift


def deficiency(loop: LoopLinks, prismatic: BoolArray, shift: int,
               elimination: _Elimination | None = None) -> int:
    """How far the matrix polynomial of ``shift`` falls short of full rank (0: a regular pencil).

    Chains with several prismatic joints can make it singular for every hidden value.
    ``elimination``: that of ``loop`` and ``shift`` where already formed (:func:`eliminate`);
    where it carries the leading coefficient's condition (M at one point of the projective
    line) and that is below 1e10 at some pose, M has full rank there and the answer is 0
    without the singular values at two more points.
    """
    if elimination is not None and elimination.lead_cond is not None and np.any(
            elimination.lead_cond < 1e10):  # M has full rank at a point: a regular pencil
        return 0
    M = (_eliminate(loop, prismatic, shift) if elimination is None else elimination).M
    x = np.array([0.4142, -1.7321])
    values = (M[:, None, 0] + x[:, None, None] * M[:, None, 1]
              + (x * x)[:, None, None] * M[:, None, 2])
    sigma = np.linalg.svd(values, compute_uv=False)
    rank = np.sum(sigma > 1e-10 * sigma[..., :1], axis=-1)
    return int(M.shape[-1] - rank.max(initial=0))


def _complete_rank(M: FloatArray, missing: int) -> FloatArray:
    """Add a random rank-``missing`` polynomial U D(x) Vᵀ: a regular pencil keeping the true roots.

    Hochstenbach, Mehl and Plestenjak, "Solving singular generalized eigenvalue
    problems by a rank-completing perturbation", SIAM J. Matrix Anal. Appl. 40(3), 2019.
    """
    size = M.shape[-1]
    rng = np.random.default_rng(1993)
    U, V = rng.normal(size=(size, missing)), rng.normal(size=(size, missing))
    D = rng.normal(size=(3, missing, missing))
    scale = np.abs(M).max(axis=(1, 2, 3))[:, None, None, None]
    return M + scale * (U @ D @ V.T)[None]


def candidates(loop: LoopLinks, prismatic: BoolArray, shift: int, missing: int = 0) -> tuple[
        FloatArray, BoolArray, FloatArray]:
    """Joint-value candidates ``(N, C, 6)`` of the relabelling ``shift``, a mask and the condition.

    Each real hidden root gives one candidate; where the null space is larger
    (solutions sharing the hidden joint's value) every eigenpair of the shift
    structure on its :data:`WIDE_NULL` smallest singular vectors gives one (the
    wrong ones fail the polish). Where the pencil is singular
    (``missing`` > 0) its rank is completed first and every eigenpair of the shift
    structure on the null space gives a candidate.
    """
    compiled_pencil = None if missing else _pencil_roots(loop, prismatic, shift)
    if compiled_pencil is not None:
        elimination, hidden, real, cond = compiled_pencil
    else:
        elimination = _eliminate(loop, prismatic, shift)
        if missing:
            elimination = elimination._replace(M=_complete_rank(elimination.M, missing))
        hidden, real, cond = _hidden_roots(elimination, bool(prismatic[elimination.order[2]]))
    _j1, _j2, j3, j4, j5, _j6 = elimination.order
    cond = np.maximum(cond, elimination.right_cond)
    N, roots = hidden.shape
    width = 2 * (missing + 2) if missing else 1 + 2 * WIDE_NULL
    q = np.full((N, roots * width, 6), np.nan)
    valid = np.zeros((N, roots * width), dtype=bool)
    pose, root = np.nonzero(real)
    if pose.size == 0:
        return q, valid, cond
    value = hidden[pose, root]
    # the matrix at the root, homogeneous in the half-angle (no overflow near π)
    if prismatic[j3]:
        h, t = np.ones_like(value), value
    else:
        h, t = np.cos(value / 2.0), np.sin(value / 2.0)
    M = _eliminate(loop, prismatic, shift).M[pose] if missing else elimination.M[pose]
    r = missing + 2
    g4, g5 = elimination.grid
    K = value.shape[0]
    p4, p5 = bool(prismatic[j4]), bool(prismatic[j5])
    shift4, shift5 = elimination.dialytic_shift

    def at_root(rows: BoolArray | slice) -> FloatArray:
        """The matrix at the root of the given rows, homogeneous in the half-angle."""
        hh, ht, tt = (h * h)[rows], (h * t)[rows], (t * t)[rows]
        return (hh[:, None, None] * M[rows, 0] + ht[:, None, None] * M[rows, 1]
                + tt[:, None, None] * M[rows, 2])

    def angles(x4: npt.NDArray[Any], x5: npt.NDArray[Any]) -> FloatArray:
        return np.stack([_angle_from_tangent(x4, p4, shift4),
                         _angle_from_tangent(x5, p5, shift5)], -1)

    def ratios(vec: npt.NDArray[Any]) -> tuple[npt.NDArray[Any], ...]:
        K = vec.shape[0]
        return (_ratio(vec[:, :-1, :].reshape(K, -1), vec[:, 1:, :].reshape(K, -1)),
                _ratio(vec[:, :, :-1].reshape(K, -1), vec[:, :, 1:].reshape(K, -1)))

    solved: list[tuple[FloatArray, BoolArray]] = []  # joints (K, 6) with a mask, per slot
    options: list[tuple[FloatArray, BoolArray]] = []  # dialytic values (K, 2), the same
    compiled = None if missing else _rr_kernels.regular_roots(
        M, value, bool(prismatic[j3]), _probe(M.shape[-1]), (g4, g5), (p4, p5),
        (shift4, shift5), np.stack(loop)[:, pose].transpose(1, 0, 2), prismatic,
        elimination.order, elimination.b0[pose], elimination.pinv[pose], PLANE_TOL,
        DOUBLE_NULL_TOL)
    if compiled is not None:
        joints, planar = compiled
        solved.append((joints, np.ones(K, bool)))  # one null vector
    else:
        span, planar = _null_space(at_root(slice(None)), r)
        grid = span.reshape(-1, g4, g5, r)  # real; complex where eigenvectors combine it
    if missing:
        # every eigenpair of either shift structure (the null space holds spurious vectors)
        basis = grid.astype(complex)
        e4, c4 = _shift_eigen(basis, slice(0, g4 - 1), slice(1, g4), 1)
        e5, c5 = _shift_eigen(basis, slice(0, g5 - 1), slice(1, g5), 2)
        for k in range(r):
            vec = np.einsum("kabm,km->kab", basis, c4[:, :, k])
            options.append((angles(e4[:, k], ratios(vec)[1]), np.ones(K, bool)))
            vec = np.einsum("kabm,km->kab", basis, c5[:, :, k])
            options.append((angles(ratios(vec)[0], e5[:, k]), np.ones(K, bool)))
    else:
        if compiled is None:
            options.append((angles(*ratios(grid[..., 0])), np.ones(K, bool)))  # one null vector
        if np.any(planar):
            # several solutions share the hidden value: every eigenpair of the shift
            # structure on the WIDE_NULL smallest right singular vectors
            _, _, Vt = np.linalg.svd(at_root(planar))
            wide = np.swapaxes(Vt[:, -WIDE_NULL:, :], -1, -2).reshape(-1, g4, g5, WIDE_NULL)
            wide = wide.astype(complex)
            e4, c4 = _shift_eigen(wide, slice(0, g4 - 1), slice(1, g4), 1)
            e5, c5 = _shift_eigen(wide, slice(0, g5 - 1), slice(1, g5), 2)
            for k in range(WIDE_NULL):
                x5 = ratios(np.einsum("kabm,km->kab", wide, c4[:, :, k]))[1]
                x4 = ratios(np.einsum("kabm,km->kab", wide, c5[:, :, k]))[0]
                for pair in (angles(e4[:, k], x5), angles(x4, e5[:, k])):
                    full = np.zeros((K, 2))
                    full[planar] = pair
                    options.append((full, planar))
    solved += [(_back_substitute(loop, prismatic, elimination, pose, value, values45), ok)
               for values45, ok in options]
    for slot, (joints, ok) in enumerate(solved):
        q[pose, width * root + slot] = joints
        valid[pose, width * root + slot] = ok & np.all(np.isfinite(joints), axis=-1)
    return q, valid, cond


def _null_space(matrix: FloatArray, r: int) -> tuple[FloatArray, BoolArray]:
    """Null vectors of the matrices (K, S, S) at the roots: a basis (K, S, r) and a plane mask.

    For r = 2 (a regular pencil) one step of inverse iteration from two fixed random
    vectors gives the null direction; the two results are parallel unless the null
    space is a plane. Otherwise, or where a matrix is exactly singular, an SVD.
    """
    K, size = matrix.shape[:2]
    if r == 2:
        probe = _probe(size)
        try:
            z = np.linalg.solve(matrix, np.broadcast_to(probe, (K, size, 2)))
        except np.linalg.LinAlgError:
            pass
        else:
            z = z / np.linalg.norm(z, axis=1, keepdims=True)
            # a second null direction: the part of z2 orthogonal to z1, if M nearly kills it
            w = z[:, :, 1] - np.sum(z[:, :, 0] * z[:, :, 1], axis=1)[:, None] * z[:, :, 0]
            w_size = np.linalg.norm(w, axis=1)
            residual = np.linalg.norm(np.einsum("kij,kj->ki", matrix, w), axis=1)
            scale = np.linalg.norm(matrix, axis=(1, 2))
            planar = (w_size > PLANE_TOL) & (residual <= DOUBLE_NULL_TOL * scale * w_size)
            if np.all(np.isfinite(z)):
                return z, planar
    _, sigma, Vt = np.linalg.svd(matrix)
    planar = sigma[:, -2] <= DOUBLE_NULL_TOL * sigma[:, 0]
    return np.swapaxes(Vt[:, -r:, :], -1, -2)[:, :, ::-1], planar


@lru_cache(maxsize=8)
def _probe(size: int) -> FloatArray:
    """Two fixed random vectors of length ``size`` (read-only), for inverse iteration."""
    probe = np.random.default_rng(size).normal(size=(size, 2))
    probe.setflags(write=False)
    return probe


def _back_substitute(loop: LoopLinks, prismatic: BoolArray, elimination: _Elimination,
                     pose: npt.NDArray[np.intp], hidden: FloatArray,
                     values45: FloatArray) -> FloatArray:
    """All six joint values from the hidden one and the two dialytic ones ``(K, 2)``."""
    j1, j2, j3, j4, j5, j6 = elimination.order
    sub = LoopLinks(*(field[pose] for field in loop))
    A = _links(sub, prismatic, (j3, j4, j5), np.column_stack([hidden, values45]))
    left = A[:, 0] @ A[:, 1] @ A[:, 2]
    f_left = _fourteen(left[:, :3, 2], left[:, :3, 3])
    weights = f_left - elimination.b0[pose]
    monomials = np.einsum("kme,ke->km", elimination.pinv[pose], weights)  # (K, 8): B[:, 1:] order
    # monomial (a, b) of (j1, j2) sits at a*3 + b - 1
    values = {}
    for j, (one, two) in ((j1, (2, 5)), (j2, (0, 1))):
        values[j] = (monomials[:, one] if prismatic[j]
                     else np.arctan2(monomials[:, two], monomials[:, one]))
    A = _links(sub, prismatic, (j1, j2), np.column_stack([values[j1], values[j2]]))
    head = A[:, 0] @ A[:, 1] @ left
    # A_j6 = head^{-1}: its rotation R_z(θ) R_x(α) has first column (cos θ, sin θ, 0)
    angle = np.arctan2(head[:, 0, 1], head[:, 0, 0])
    values[j6] = angle - sub.theta[:, j6]
    values[j3], values[j4], values[j5] = hidden, values45[:, 0], values45[:, 1]
    return np.stack([values[j] for j in range(6)], axis=-1)
