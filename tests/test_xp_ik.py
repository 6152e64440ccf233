"""dhkin.xp.ik: the closed-form IK on PyTorch, JAX and array-api-strict arrays (issue 21).

Every backend's solutions equal the NumPy reference's (the same code on NumPy arrays) to
1e-12 in float64, with the same masks and branch labels; the NumPy reference agrees with
Robot.ik; gradients with respect to the pose agree with central differences.
"""

from __future__ import annotations

import numpy as np
import pytest

import dhkin
from dhkin.errors import DHKinError, NoClosedFormError
from dhkin.ik.closed_form import plan_of


def _has_closed_form(name: str) -> bool:
    try:
        plan_of(dhkin.models.get(name))
    except NoClosedFormError:
        return False
    return True


CLOSED_FORM = [name for name in dhkin.models.names() if _has_closed_form(name)]


def _torch():
    torch = pytest.importorskip("torch")
    return torch.asarray, lambda a: a.numpy()


def _jax():
    jax = pytest.importorskip("jax")
    jax.config.update("jax_enable_x64", True)
    import jax.numpy as jnp

    return jnp.asarray, np.asarray


def _strict():
    xp = pytest.importorskip("array_api_strict")
    return xp.asarray, np.asarray


BACKENDS = {"torch": _torch, "jax": _jax, "array_api_strict": _strict}

JAX_MODELS = ("puma560", "stanford", "cylindrical_wrist", "cylindrical", "planar_elbow",
              "scara", "spherical_wrist", "ur5")
"""One model of each closed-form family and positioner for JAX (which compiles each eager
operation once per shape, seconds per model on a loaded CPU); PyTorch and
array-api-strict run every model."""
BACKEND_MODELS = [(backend, name) for backend in sorted(BACKENDS) for name in CLOSED_FORM
                  if backend != "jax" or name in JAX_MODELS]


def _poses(robot: dhkin.Robot, count: int, seed: int) -> np.ndarray:
    """Poses of random configurations within the limits (and ±3 rad / ±1 m)."""
    rng = np.random.default_rng(seed)
    bound = np.where(np.array([kind == "R" for kind in robot.kinds]), 3.0, 1.0)
    lower = np.maximum(robot.qlim[0], -bound)
    upper = np.minimum(robot.qlim[1], bound)
    return robot.fk(rng.uniform(lower, upper, (count, robot.n)))


def test_every_closed_form_model_is_covered():
    """The models with a closed form include the benchmarks' families."""
    assert {"puma560", "ur5", "stanford", "scara"} <= set(CLOSED_FORM)


def test_jax_models_have_every_family():
    """JAX's subset has every (family, positioner) of the closed-form models."""
    def plans(names):
        return {(plan_of(dhkin.models.get(n)).family, plan_of(dhkin.models.get(n)).position)
                for n in names}

    assert set(JAX_MODELS) <= set(CLOSED_FORM)
    assert plans(JAX_MODELS) == plans(CLOSED_FORM)


@pytest.mark.parametrize(("backend", "name"), BACKEND_MODELS)
def test_backend_equals_numpy_reference(name, backend):
    """float64 solutions of each backend equal NumPy's to 1e-12, same masks and labels."""
    to_array, to_numpy = BACKENDS[backend]()
    robot = dhkin.models.get(name)
    T = _poses(robot, 30, seed=len(name))
    reference = dhkin.xp.ik(robot, T)
    found = robot.ik(to_array(T))
    q, valid, branches = (to_numpy(x) for x in (found.q, found.valid, found.branches))
    assert q.dtype == np.float64
    assert q.shape == reference.q.shape
    np.testing.assert_array_equal(valid, reference.valid)
    assert valid.any(axis=-1).all()  # every pose of a configuration is reached
    np.testing.assert_allclose(q, reference.q, rtol=0.0, atol=1e-12)  # NaN where NaN
    np.testing.assert_array_equal(branches[valid], reference.branches[valid])
    assert found.names == reference.names


@pytest.mark.parametrize("name", CLOSED_FORM)
def test_numpy_reference_agrees_with_robot_ik(name):
    """Each solution of Robot.ik is a valid branch of dhkin.xp.ik, and vice versa."""
    robot = dhkin.models.get(name)
    T = _poses(robot, 20, seed=3)
    found = dhkin.xp.ik(robot, T)
    packed = robot.ik(T)
    revolute = np.array([kind == "R" for kind in robot.kinds])
    for k in range(T.shape[0]):
        ours = found.q[k][found.valid[k]]
        theirs = packed.q[k][packed.valid[k]]
        gap = theirs[:, None, :] - ours[None, :, :]
        gap = np.where(revolute, np.abs(np.angle(np.exp(1j * gap))), np.abs(gap)).max(axis=-1)
        assert np.all(gap.min(axis=1) < 1e-8), (name, k)  # every packed one is ours
        assert np.all(gap.min(axis=0) < 1e-8), (name, k)  # ours are packed (or merged)


def test_float32_stays_float32():
    torch = pytest.importorskip("torch")
    robot = dhkin.models.ur5()
    T = torch.asarray(_poses(robot, 5, seed=1), dtype=torch.float32)
    found = robot.ik(T)
    assert found.q.dtype == torch.float32
    assert found.valid.shape == (5, 8)
    assert bool(found.valid.any(dim=-1).all())


def test_bad_pose_names_the_argument():
    torch = pytest.importorskip("torch")
    robot = dhkin.models.puma560()
    with pytest.raises(DHKinError, match="`T`"):
        robot.ik(torch.zeros((3, 4)))
    bad = torch.asarray(_poses(robot, 2, seed=1))
    bad[1, 0, 3] = float("nan")
    with pytest.raises(DHKinError, match="finite"):
        robot.ik(bad)


def test_no_closed_form_raises():
    torch = pytest.importorskip("torch")
    robot = dhkin.models.panda()
    with pytest.raises(NoClosedFormError):
        dhkin.xp.ik(robot, torch.asarray(np.eye(4)))


def test_limits_are_masks():
    """limits=False keeps branches outside the limits that limits=True drops."""
    robot = dhkin.models.puma560()
    T = _poses(robot, 30, seed=5)
    inside = dhkin.xp.ik(robot, T).valid
    every = dhkin.xp.ik(robot, T, limits=False)
    assert np.all(every.valid[inside])
    q = every.q[every.valid & ~inside]
    lower, upper = robot.qlim
    assert q.size
    assert np.all(np.any((q < lower - 1e-12) | (q > upper + 1e-12), axis=-1))


def _central(function, T: np.ndarray, step: float = 1e-6) -> np.ndarray:
    grad = np.zeros_like(T)
    for index in np.ndindex(*T.shape):
        up, down = T.copy(), T.copy()
        up[index] += step
        down[index] -= step
        grad[index] = (function(up) - function(down)) / (2.0 * step)
    return grad


@pytest.mark.parametrize("name", ["puma560", "ur5", "stanford", "scara"])
def test_torch_gradient_matches_central_differences(name):
    torch = pytest.importorskip("torch")
    robot = dhkin.models.get(name)
    T = _poses(robot, 1, seed=13)[0]  # away from singular poses
    valid = dhkin.xp.ik(robot, T).valid
    weights = np.random.default_rng(2).normal(size=(valid.shape[0], robot.n))

    def value(pose: np.ndarray) -> float:
        found = dhkin.xp.ik(robot, pose)
        assert np.array_equal(found.valid, valid)  # away from a singular pose
        return float(np.sum(np.where(valid[:, None], found.q, 0.0) * weights))

    pose = torch.asarray(T, requires_grad=True)
    found = robot.ik(pose)
    total = torch.sum(torch.where(torch.asarray(valid)[:, None], found.q, 0.0)
                      * torch.asarray(weights))
    (grad,) = torch.autograd.grad(total, pose)
    expected = _central(value, T)
    np.testing.assert_allclose(grad.numpy(), expected, rtol=1e-6,
                               atol=1e-6 * np.abs(expected).max())


@pytest.mark.parametrize("name", ["puma560", "ur5"])
def test_jax_gradient_matches_central_differences(name):
    jax = pytest.importorskip("jax")
    jax.config.update("jax_enable_x64", True)
    import jax.numpy as jnp

    robot = dhkin.models.get(name)
    T = _poses(robot, 1, seed=12)[0]
    valid = dhkin.xp.ik(robot, T).valid
    weights = np.random.default_rng(4).normal(size=(valid.shape[0], robot.n))

    def total(pose):
        found = dhkin.xp.ik(robot, pose)
        return jnp.sum(jnp.where(valid[:, None], found.q, 0.0) * weights)

    def value(pose: np.ndarray) -> float:  # the same solver on NumPy, which JAX equals
        found = dhkin.xp.ik(robot, pose)
        return float(np.sum(np.where(valid[:, None], found.q, 0.0) * weights))

    grad = np.asarray(jax.jit(jax.grad(total))(jnp.asarray(T)))  # one compile, not op by op
    assert float(total(jnp.asarray(T))) == pytest.approx(value(T), abs=1e-12)
    expected = _central(value, T)
    np.testing.assert_allclose(grad, expected, rtol=1e-6, atol=1e-6 * np.abs(expected).max())


def test_jax_jit_traces_the_solver():
    jax = pytest.importorskip("jax")
    jax.config.update("jax_enable_x64", True)
    import jax.numpy as jnp

    robot = dhkin.models.ur5()
    T = _poses(robot, 16, seed=7)
    solve = jax.jit(lambda pose: dhkin.xp.ik(robot, pose)[:3])
    q, valid, _ = solve(jnp.asarray(T))
    reference = dhkin.xp.ik(robot, T)
    np.testing.assert_array_equal(np.asarray(valid), reference.valid)
    np.testing.assert_allclose(np.asarray(q), reference.q, rtol=0.0, atol=1e-12)


def test_plan_is_the_robots():
    """dhkin.xp.ik solves with the plan that Robot.ik uses."""
    robot = dhkin.models.puma560()
    found = dhkin.xp.ik(robot, _poses(robot, 2, seed=1))
    assert found.q.shape[-2] == 8
    assert plan_of(robot).family == "spherical-wrist"


def _pieper_robot() -> dhkin.Robot:
    from tests.ik.arms import pieper_arm

    return pieper_arm(np.random.default_rng(13))


def _cartesian_robot() -> dhkin.Robot:
    rows = [(0, -np.pi / 2, 0, 0), (0, -np.pi / 2, 0, -np.pi / 2), (0, 0, 0, 0),
            (0, -np.pi / 2, 0.2, 0), (0, np.pi / 2, 0, 0), (0, 0, 0.1, 0)]
    return dhkin.Robot.from_table(rows, joints="PPPRRR")


def _reversed_robot() -> dhkin.Robot:
    """A 6R arm whose spherical wrist is at joints 1-3 (solved on the reversed chain)."""
    from dhkin import frames
    from dhkin.ik.structure import chain_of
    from tests.ik.arms import elbow_arm

    chain = chain_of(elbow_arm(np.random.default_rng(3), frames=False)).reversed()
    return frames.assign(chain.points, chain.axes, chain.kinds, tool=chain.M)


TABLE_ARMS = {"pieper": _pieper_robot, "cartesian": _cartesian_robot,
              "reversed": _reversed_robot}
"""Arms (built from tables) of the plans that no model uses."""


def _conditioned(robot: dhkin.Robot, q: np.ndarray, valid: np.ndarray) -> np.ndarray:
    """Per branch (N, m): ε / σ_min(J) at the solution, how far rounding of the pose alone
    moves the solution (inf where the branch is not valid)."""
    flat = np.where(valid[..., None], q, 0.0).reshape(-1, robot.n)
    sigma = np.linalg.svd(robot.jacobian(flat), compute_uv=False)[:, -1]
    spread = np.finfo(float).eps / np.maximum(sigma, 1e-300)
    return np.where(valid, spread.reshape(valid.shape), np.inf)


@pytest.mark.parametrize("backend", sorted(BACKENDS))
@pytest.mark.parametrize("arm", sorted(TABLE_ARMS))
def test_table_arms_equal_numpy_reference(arm, backend):
    """Pieper's quartic, three prismatic joints and the reversed chain on every backend:
    NumPy's masks and labels; solutions to 1e-12, or, where rounding of the pose moves them
    more (1e3 ε/σ_min(J) above that: a near-singular wrist, an ill-conditioned root of
    Pieper's quartic), within that; most to 1e-14; each reproduces its pose."""
    from dhkin.ik.closed_form import plan_of as plan

    robot = TABLE_ARMS[arm]()
    used = plan(robot)
    assert {"pieper": used.position == "pieper", "cartesian": used.position == "cartesian",
            "reversed": used.reversed}[arm]
    to_array, to_numpy = BACKENDS[backend]()
    T = _poses(robot, 30, seed=7)
    reference = dhkin.xp.ik(robot, T)
    found = robot.ik(to_array(T))
    q, valid, branches = (to_numpy(x) for x in (found.q, found.valid, found.branches))
    np.testing.assert_array_equal(valid, reference.valid)
    assert valid.any(axis=-1).all()
    np.testing.assert_array_equal(branches[valid], reference.branches[valid])
    spread = _conditioned(robot, reference.q, reference.valid)
    gap = np.abs(q - reference.q).max(axis=-1)
    assert np.all(gap[valid] <= np.maximum(1e3 * spread[valid], 1e-12))
    assert np.median(gap[valid]) <= 1e-14
    poses = robot.fk(q[valid])
    T_each = np.broadcast_to(T[:, None], (*valid.shape, 4, 4))[valid]
    assert np.abs(poses - T_each).max() <= 1e-10


def test_ur5_near_singular_deviation_is_the_poses_conditioning():
    """UR5 at a near-singular pose (s5 = 3e-5, elbow nearly folded): PyTorch's solutions
    deviate from NumPy's by ~2e-10, within 1e3 ε/σ_min(J) (σ_min = 1.5e-7), because θ1
    and θ5 differ by a few ulps (PyTorch's atan2/acos) and the pose determines θ6 only to
    ε/s5; the masks agree and every solution reproduces the pose to 1e-15."""
    torch = pytest.importorskip("torch")
    robot = dhkin.models.ur5()
    q_true = np.random.default_rng(10000).uniform(-np.pi, np.pi, (10000, 6))[5258]
    T = robot.fk(np.stack([q_true, *_configurations_away(robot)]))
    reference = dhkin.xp.ik(robot, T)
    found = robot.ik(torch.asarray(T))
    q, valid = found.q.numpy(), found.valid.numpy()
    np.testing.assert_array_equal(valid, reference.valid)
    spread = _conditioned(robot, reference.q, reference.valid)
    gap = np.abs(q - reference.q).max(axis=-1)
    assert np.all(gap[valid] <= np.maximum(1e3 * spread[valid], 1e-12))
    assert gap[0][valid[0]].max() > 1e-11  # the near-singular pose: beyond 1e-12, as found
    assert np.all(gap[1:][valid[1:]] <= 1e-12)  # the others: 1e-12
    poses = robot.fk(q[valid])
    T_each = np.broadcast_to(T[:, None], (*valid.shape, 4, 4))[valid]
    assert np.abs(poses - T_each).max() <= 1e-14


def _configurations_away(robot: dhkin.Robot) -> np.ndarray:
    """Configurations away from the singular sets, for comparison."""
    return np.random.default_rng(21).uniform(-2.5, 2.5, (5, robot.n))
