"""Tests of ``dhkin.xp``: FK, fk_all and the Jacobian through the array API (issue 21).

Every backend (array-api-strict, PyTorch CPU, JAX CPU) is compared with the NumPy path of
``Robot``; the gradients of PyTorch and JAX with central differences of an independent
product of DH matrices (``dhkin.joints.dh_transform``/``mdh_transform``).
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose

from dhkin import DHKinError, models
from dhkin import xp as backend
from dhkin.joints import dh_transform, mdh_transform

pytest.importorskip("array_api_compat")

ROOT = Path(__file__).resolve().parents[1]
STEP = 1e-6
FLOAT32_EPS = float(np.finfo(np.float32).eps)
BACKENDS = ["array_api_strict", "torch", "jax"]
MODELS = models.names()
JAX_MODELS = ("planar_elbow", "cylindrical", "scara", "stanford", "puma560", "gen3", "panda")
"""JAX compiles each eager operation once per shape (seconds per model on a loaded CPU):
it runs the one recurrence on these models, which have every joint kind, both conventions
and 2 to 7 joints, while array-api-strict and PyTorch run every model."""
BACKEND_MODELS = [(library, name) for library in BACKENDS for name in MODELS
                  if library != "jax" or name in JAX_MODELS]


class Backend:
    """One array library: NumPy arrays in, NumPy arrays out, its module name."""

    def __init__(self, name: str) -> None:
        self.name = name
        self.module = pytest.importorskip(name)
        if name == "jax":
            self.module.config.update("jax_enable_x64", True)
            self.namespace = pytest.importorskip("jax.numpy")
        else:
            self.namespace = self.module

    def asarray(self, values: np.ndarray, dtype: str = "float64"):
        """``values`` as an array of this library in ``dtype``."""
        xp = self.namespace
        values = np.asarray(values)
        flat = xp.asarray(values.ravel().tolist(), dtype=getattr(xp, dtype))
        return xp.reshape(flat, values.shape)

    def to_numpy(self, array) -> np.ndarray:
        """An array of this library as NumPy's, checked to be of this library."""
        assert type(array).__module__.partition(".")[0] in {self.name, "jaxlib"}, type(array)
        if self.name == "torch":
            return array.detach().numpy()
        return np.from_dlpack(array)

    def dtype_name(self, array) -> str:
        """``"float32"`` or ``"float64"``."""
        return str(array.dtype).rpartition(".")[2]


@pytest.fixture(params=BACKENDS)
def lib(request: pytest.FixtureRequest) -> Backend:
    """Each installed array library in turn."""
    return Backend(request.param)


def sample_q(robot, rng, shape=(2, 3)):
    """Joint values inside the limits (±π or ±0.5 m where unlimited)."""
    low, high = robot.qlim
    default = np.where(np.array([kind == "R" for kind in robot.kinds]), np.pi, 0.5)
    low = np.where(np.isfinite(low), low, -default)
    high = np.where(np.isfinite(high), high, default)
    return rng.uniform(low, high, size=(*shape, robot.n))


def reference_fk(table, q, kinds, convention="standard", base=None, tool=None):
    """base @ A_1 ... A_n @ tool by the NumPy link transforms of ``dhkin.joints`` (3.10)."""
    transform = mdh_transform if convention == "modified" else dh_transform
    T = np.eye(4) if base is None else np.asarray(base, dtype=float)
    for i, kind in enumerate(kinds):
        a, alpha, d, theta = table[i]
        if kind == "R":
            T = T @ transform(a, alpha, d, theta + q[..., i])
        else:
            T = T @ transform(a, alpha, d + q[..., i], theta)
    return T if tool is None else T @ tool


def central_differences(function, x, step=STEP):
    """d function / d x by central differences, shape ``function(x).shape + x.shape``."""
    x = np.asarray(x, dtype=float)
    columns = []
    for index in np.ndindex(x.shape):
        shift = np.zeros_like(x)
        shift[index] = step
        columns.append((function(x + shift) - function(x - shift)) / (2 * step))
    out = np.stack(columns, axis=-1)
    return out.reshape(*out.shape[:-1], *x.shape)


def test_jax_models_have_every_kind_of_chain() -> None:
    """JAX's subset has both conventions, prismatic joints, and the fewest and most joints."""
    def kinds(names):
        chains = [models.get(name) for name in names]
        return ({robot.convention.value for robot in chains},
                {"P" in robot.kinds for robot in chains},
                min(robot.n for robot in chains), max(robot.n for robot in chains))

    assert set(JAX_MODELS) <= set(MODELS)
    assert kinds(JAX_MODELS) == kinds(MODELS)


# ---------------------------------------------------------------------- dispatch


def test_handles_only_arrays_of_other_libraries(lib: Backend) -> None:
    """NumPy arrays, scalars and lists keep the NumPy path; another library's arrays do not."""
    assert not backend.handles(np.zeros(6))
    assert not backend.handles(np.float64(1.0))
    assert not backend.handles([0.0] * 6)
    assert not backend.handles(1.0)
    assert backend.handles(lib.asarray(np.zeros(6)))


def test_importing_dhkin_imports_no_array_library() -> None:
    """``import dhkin`` imports neither array-api-compat nor torch nor jax (issue 21)."""
    code = ("import sys, dhkin, dhkin.xp; "
            "print(sorted({m.split('.')[0] for m in sys.modules} & "
            "{'torch', 'jax', 'array_api_compat', 'array_api_strict', 'cupy'}))")
    env = {**os.environ, "PYTHONPATH": str(ROOT / "src")}
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          env=env, timeout=120, check=True)
    assert done.stdout.strip() == "[]"


# ---------------------------------------------------------------------- against NumPy


@pytest.mark.parametrize(("library", "name"), BACKEND_MODELS)
def test_fk_fk_all_jacobian_equal_numpy_in_float64(library: str, name: str) -> None:
    """Every model: the backend's fk, fk_all and jacobian equal NumPy's to 1e-12 (float64)."""
    lib = Backend(library)
    robot = models.get(name)
    q = sample_q(robot, np.random.default_rng(21))
    for method in ("fk", "fk_all", "jacobian"):
        expected = getattr(robot, method)(q)
        out = getattr(robot, method)(lib.asarray(q))
        assert lib.dtype_name(out) == "float64"
        actual = lib.to_numpy(out)
        assert actual.shape == expected.shape
        assert_allclose(actual, expected, rtol=0, atol=1e-12, err_msg=method)


@pytest.mark.parametrize(("library", "name"), BACKEND_MODELS)
def test_float32_input_gives_float32_within_its_rounding(library: str, name: str) -> None:
    """float32 joint values give float32 results within float32 rounding of NumPy's."""
    lib = Backend(library)
    robot = models.get(name)
    q = sample_q(robot, np.random.default_rng(32)).astype(np.float32)
    for method in ("fk", "fk_all", "jacobian"):
        expected = getattr(robot, method)(q.astype(np.float64))
        out = getattr(robot, method)(lib.asarray(q, "float32"))
        assert lib.dtype_name(out) == "float32"
        scale = max(1.0, float(np.abs(expected).max()))
        assert_allclose(lib.to_numpy(out), expected, rtol=0,
                        atol=16 * robot.n * FLOAT32_EPS * scale, err_msg=method)


@pytest.mark.parametrize("shape", [(), (1,), (2, 3)])
def test_leading_axes_map_exactly(lib: Backend, shape: tuple[int, ...]) -> None:
    """q (..., n) gives (..., 4, 4), (..., n+1, 4, 4) and (..., 6, n), as on NumPy."""
    robot = models.panda()
    q = sample_q(robot, np.random.default_rng(3), shape)
    assert lib.to_numpy(robot.fk(lib.asarray(q))).shape == (*shape, 4, 4)
    assert lib.to_numpy(robot.fk_all(lib.asarray(q))).shape == (*shape, robot.n + 1, 4, 4)
    assert lib.to_numpy(robot.jacobian(lib.asarray(q))).shape == (*shape, 6, robot.n)


def test_empty_batch_gives_empty_poses(lib: Backend) -> None:
    """A batch of no configurations gives no poses, of the core shape."""
    robot = models.puma560()
    assert lib.to_numpy(robot.fk(lib.asarray(np.zeros((0, 6))))).shape == (0, 4, 4)


def test_integer_joint_values_become_float64(lib: Backend) -> None:
    """Integer joint values are computed in float64."""
    robot = models.stanford()
    q = np.array([0, 1, 1, 0, -1, 2])
    out = robot.fk(lib.namespace.asarray(q.tolist()))
    assert lib.dtype_name(out) == "float64"
    assert_allclose(lib.to_numpy(out), robot.fk(q.astype(float)), rtol=0, atol=1e-12)


def test_torch_result_stays_on_the_input_device() -> None:
    """A tensor's pose and Jacobian are tensors on its device, in its dtype."""
    torch = pytest.importorskip("torch")
    robot = models.ur5()
    q = torch.zeros((4, 6), dtype=torch.float32, device="cpu")
    for out in (robot.fk(q), robot.fk_all(q), robot.jacobian(q)):
        assert isinstance(out, torch.Tensor)
        assert (out.device, out.dtype) == (q.device, q.dtype)


def test_jax_jit_traces_fk_and_jacobian() -> None:
    """``jax.jit`` compiles Robot.fk and Robot.jacobian (no value is read while tracing)."""
    jax = pytest.importorskip("jax")
    jax.config.update("jax_enable_x64", True)
    robot = models.puma560()
    q = sample_q(robot, np.random.default_rng(5), (7,))
    for method in (robot.fk, robot.jacobian):
        out = jax.jit(method)(jax.numpy.asarray(q))
        assert_allclose(np.asarray(out), method(q), rtol=0, atol=1e-12)


# ---------------------------------------------------------------------- bad input


def test_wrong_length_raises_naming_q(lib: Backend) -> None:
    """A joint array with the wrong last axis raises DHKinError naming q and the shape."""
    robot = models.puma560()
    for method in (robot.fk, robot.fk_all, robot.jacobian):
        with pytest.raises(DHKinError, match=r"`q` must have shape \(\.\.\., 6\).*\(3, 5\)"):
            method(lib.asarray(np.zeros((3, 5))))


def test_non_finite_value_raises_naming_the_joint(lib: Backend) -> None:
    """NaN or inf in q raises DHKinError naming the joint, never a NaN pose."""
    robot = models.puma560()
    q = np.zeros((2, 6))
    q[1, 3] = np.nan
    with pytest.raises(DHKinError, match="joint 4 must be finite"):
        robot.fk(lib.asarray(q))
    q[1, 3] = np.inf
    with pytest.raises(DHKinError, match="joint 4 must be finite"):
        robot.jacobian(lib.asarray(q))


def test_complex_joint_values_are_refused() -> None:
    """Complex joint values raise DHKinError naming q."""
    torch = pytest.importorskip("torch")
    with pytest.raises(DHKinError, match="`q` must hold real numbers"):
        models.puma560().fk(torch.zeros(6, dtype=torch.complex128))


def test_table_of_the_wrong_shape_or_kinds_raises(lib: Backend) -> None:
    """fk_from_table names `table` or `kinds` when they disagree or are malformed."""
    table = lib.asarray(models.puma560().table)
    q = lib.asarray(np.zeros(6))
    with pytest.raises(DHKinError, match=r"`table` must have shape \(5, 4\)"):
        backend.fk_from_table(table, lib.asarray(np.zeros(5)), kinds="RRRRR")
    with pytest.raises(DHKinError, match="`kinds` must be a string"):
        backend.fk_from_table(table, q, kinds="RRRXRR")
    with pytest.raises(DHKinError, match="`base` must be one 4x4 transform"):
        backend.fk_from_table(table, q, kinds="RRRRRR", base=lib.asarray(np.eye(3)))


# ---------------------------------------------------------------------- the table as an array


@pytest.mark.parametrize("name", ["stanford", "panda", "gen3", "scara"])
def test_fk_from_table_equals_the_product_of_link_transforms(lib: Backend, name: str) -> None:
    """fk/fk_all/jacobian_from_table equal the robot's for its table, base and tool."""
    robot = models.get(name)
    q = sample_q(robot, np.random.default_rng(8))
    options = {"kinds": robot.kinds, "convention": robot.convention.value,
               "base": robot.base, "tool": robot.tool}
    table = lib.asarray(robot.table)
    assert_allclose(lib.to_numpy(backend.fk_from_table(table, lib.asarray(q), **options)),
                    reference_fk(robot.table, q, robot.kinds, robot.convention.value,
                                 robot.base, robot.tool), rtol=0, atol=1e-12)
    assert_allclose(lib.to_numpy(backend.fk_all_from_table(table, lib.asarray(q), **options)),
                    robot.fk_all(q), rtol=0, atol=1e-12)
    assert_allclose(lib.to_numpy(backend.jacobian_from_table(table, lib.asarray(q), **options)),
                    robot.jacobian(q), rtol=0, atol=1e-12)
    as_arrays = {**options, "base": lib.asarray(robot.base), "tool": lib.asarray(robot.tool)}
    assert_allclose(lib.to_numpy(backend.fk_from_table(table, lib.asarray(q), **as_arrays)),
                    robot.fk(q), rtol=0, atol=1e-12)


# ---------------------------------------------------------------------- gradients


def torch_jacobian(function, x):
    """torch.autograd's derivative of ``function`` at NumPy ``x`` (float64), as NumPy."""
    torch = pytest.importorskip("torch")
    value = torch.autograd.functional.jacobian(function, torch.asarray(x, dtype=torch.float64))
    return value.numpy()


def jax_jacobian(function, x):
    """jax.jacrev's derivative of ``function`` at NumPy ``x`` (float64), as NumPy."""
    jax = pytest.importorskip("jax")
    jax.config.update("jax_enable_x64", True)
    return np.asarray(jax.jacrev(function)(jax.numpy.asarray(x)))


DERIVATIVES = {"torch": torch_jacobian, "jax": jax_jacobian}


@pytest.mark.parametrize("library", ["torch", "jax"])
@pytest.mark.parametrize("name", ["puma560", "stanford", "panda"])
def test_gradient_of_fk_in_q_matches_central_differences(library: str, name: str) -> None:
    """d fk / d q by autograd equals central differences to 1e-6 relative."""
    robot = models.get(name)
    q = sample_q(robot, np.random.default_rng(13), ())
    derivative = DERIVATIVES[library](robot.fk, q)
    expected = central_differences(robot.fk, q)
    assert derivative.shape == (4, 4, robot.n)
    assert_allclose(derivative, expected, rtol=1e-6, atol=1e-6 * np.abs(expected).max())


def torch_gradient(function, x):
    """torch.autograd's gradient of the scalar ``function`` at NumPy ``x``, as NumPy."""
    torch = pytest.importorskip("torch")
    x = torch.asarray(np.array(x), dtype=torch.float64, requires_grad=True)
    function(x).backward()
    return x.grad.numpy()


def jax_gradient(function, x):
    """jax.grad of the scalar ``function`` at NumPy ``x``, as NumPy."""
    jax = pytest.importorskip("jax")
    jax.config.update("jax_enable_x64", True)
    return np.asarray(jax.grad(function)(jax.numpy.asarray(x)))


GRADIENTS = {"torch": torch_gradient, "jax": jax_gradient}


@pytest.mark.parametrize("library", ["torch", "jax"])
@pytest.mark.parametrize("name", ["puma560", "stanford", "panda"])
def test_gradient_of_fk_in_the_dh_table_matches_central_differences(
    library: str, name: str
) -> None:
    """The calibration gradient: d/d table of a weighted sum of the poses of a batch equals
    central differences of the NumPy product of link transforms to 1e-6 relative."""
    robot = models.get(name)
    rng = np.random.default_rng(14)
    q = sample_q(robot, rng, (3,))
    weights = rng.normal(size=(3, 4, 4))
    convention = robot.convention.value

    def loss(table):
        pose = backend.fk_from_table(table, DERIVATIVES_INPUT[library](q), kinds=robot.kinds,
                                     convention=convention, base=robot.base, tool=robot.tool)
        return (pose * DERIVATIVES_INPUT[library](weights)).sum()

    gradient = GRADIENTS[library](loss, robot.table)
    expected = central_differences(
        lambda table: np.sum(weights * reference_fk(table, q, robot.kinds, convention,
                                                    robot.base, robot.tool)),
        robot.table)
    assert gradient.shape == (robot.n, 4)
    assert np.abs(expected).max() > 0.1
    assert_allclose(gradient, expected, rtol=1e-6, atol=1e-6 * np.abs(expected).max())


def _torch_tensor(values):
    torch = pytest.importorskip("torch")
    return torch.asarray(values, dtype=torch.float64)


def _jax_array(values):
    jax = pytest.importorskip("jax")
    return jax.numpy.asarray(values)


DERIVATIVES_INPUT = {"torch": _torch_tensor, "jax": _jax_array}


@pytest.mark.parametrize("library", ["torch", "jax"])
@pytest.mark.parametrize("name", ["puma560", "panda", "scara"])
def test_jacobian_columns_are_the_derivative_of_the_pose(library: str, name: str) -> None:
    """J's linear rows are d p / d q and its angular rows ω with [ω]× = (dR/dq) Rᵀ."""
    robot = models.get(name)
    q = sample_q(robot, np.random.default_rng(15), ())
    derivative = DERIVATIVES[library](robot.fk, q)  # (4, 4, n)
    R = robot.fk(q)[:3, :3]
    W = np.einsum("ijk,lj->kil", derivative[:3, :3], R)  # (n, 3, 3): dR/dq_k R^T
    omega = np.stack([W[:, 2, 1], W[:, 0, 2], W[:, 1, 0]], axis=0)
    J = robot.jacobian(DERIVATIVES_INPUT[library](q))
    J = J.numpy() if library == "torch" else np.asarray(J)
    assert_allclose(J[:3], derivative[:3, 3], rtol=0, atol=1e-12)
    assert_allclose(J[3:], omega, rtol=0, atol=1e-12)


def test_torch_gradient_flows_into_a_tensor_base() -> None:
    """A base given as a tensor is differentiated too (hand-eye calibration): d p / d base_p = I."""
    torch = pytest.importorskip("torch")
    robot = models.ur5()
    base = torch.eye(4, dtype=torch.float64, requires_grad=True)
    table = torch.asarray(np.array(robot.table))
    T = backend.fk_from_table(table, torch.zeros(6, dtype=torch.float64), kinds=robot.kinds,
                              base=base)
    T[0, 3].backward()
    assert base.grad is not None
    assert float(base.grad[0, 3]) == 1.0
    assert float(T[0, 3].detach()) == pytest.approx(robot.fk(np.zeros(6))[0, 3], abs=1e-12)
