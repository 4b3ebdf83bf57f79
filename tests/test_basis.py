"""Consistency orders, errors and operator mechanics of the basis builders."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import meshfree as mf
from meshfree.basis import CSPM, MSPH, SPH, IllConditionedMomentMatrix, UnsupportedDerivative

from .conftest import KERNELS, clouds, random_quadratic


def _build_or_fall_back(builder_class, kernel, points, volumes, h):
    """Operators of the cloud; particles whose B is ill-conditioned are checked to be reported
    consistently and are then excluded (through the opt-in SPH fallback)."""
    builder = builder_class(kernel=kernel)
    try:
        return builder.operators(points, volumes, h), np.ones(points.shape[0], dtype=bool)
    except IllConditionedMomentMatrix as error:
        assert np.all(~(error.conditions <= builder.max_condition))
        ops = builder_class(kernel=kernel, fallback="sph").operators(points, volumes, h)
        np.testing.assert_array_equal(np.sort(ops.fallback_particles), np.sort(error.particles))
        exact = np.ones(points.shape[0], dtype=bool)
        exact[ops.fallback_particles] = False
        return ops, exact


def _relative_error(approximation, exact):
    return np.abs(approximation - exact).max() / max(np.abs(exact).max(), 1e-300)


@pytest.mark.parametrize("kernel_class", KERNELS)
@settings(max_examples=30)
@given(cloud=clouds(), seed=st.integers(0, 2**32 - 1))
def test_msph_reproduces_every_quadratic(kernel_class, cloud, seed):
    points, volumes, h, _ = cloud
    dim = points.shape[1]
    c, b, a = random_quadratic(np.random.default_rng(seed), dim)
    f = c + points @ b + 0.5 * np.einsum("ni,ij,nj->n", points, a, points)
    ops, exact = _build_or_fall_back(MSPH, kernel_class(), points, volumes, h)
    assert exact.any()
    assert _relative_error(ops.value(f)[exact], f[exact]) < 1e-8
    assert _relative_error(ops.gradient(f)[exact], (b + points @ a)[exact]) < 1e-8
    hessian = ops.hessian(f)[exact]
    assert _relative_error(hessian, np.broadcast_to(a, hessian.shape)) < 1e-8


@pytest.mark.parametrize("kernel_class", KERNELS)
@settings(max_examples=30)
@given(cloud=clouds(), seed=st.integers(0, 2**32 - 1))
def test_cspm_reproduces_every_linear_field(kernel_class, cloud, seed):
    points, volumes, h, _ = cloud
    c, b, _ = random_quadratic(np.random.default_rng(seed), points.shape[1])
    f = c + points @ b
    ops, exact = _build_or_fall_back(CSPM, kernel_class(), points, volumes, h)
    assert exact.any()
    assert _relative_error(ops.value(f)[exact], f[exact]) < 1e-8
    gradient = ops.gradient(f)[exact]
    assert _relative_error(gradient, np.broadcast_to(b, gradient.shape)) < 1e-8


@pytest.mark.parametrize("kernel_class", KERNELS)
@settings(max_examples=10)
@given(cloud=clouds(dims=(2,)), seed=st.integers(0, 2**32 - 1))
def test_cspm_does_not_reproduce_quadratics(kernel_class, cloud, seed):
    """The first-order basis is exactly first order: a curved field is not reproduced."""
    points, volumes, h, _ = cloud
    f = 1.0 + points[:, 0] ** 2 + points[:, 1] ** 2
    ops, exact = _build_or_fall_back(CSPM, kernel_class(), points, volumes, h)
    assert _relative_error(ops.value(f)[exact], f[exact]) > 1e-6


@pytest.mark.parametrize("kernel_class", KERNELS)
def test_sph_error_for_constant_and_linear_fields_shrinks_into_the_interior(kernel_class):
    """SPH is not exact for a constant or a linear field. On a regular lattice its error is
    small in the interior, where the support is full and symmetric, and large at the free
    surface; the figures are measured here (and printed with -s)."""
    n, ratio = 30, 1.5
    points = np.stack(np.meshgrid(np.arange(n + 0.0), np.arange(n + 0.0), indexing="ij"), -1).reshape(-1, 2)
    kernel = kernel_class()
    ops = SPH(kernel=kernel).operators(points, np.ones(len(points)), ratio)
    reach = kernel.support * ratio
    interior = np.all((points > reach) & (points < n - 1 - reach), axis=1)
    constant, linear, slope = np.ones(len(points)), 1.0 + 2.0 * points[:, 0] - points[:, 1], np.array([2.0, -1.0])
    value_error = np.abs(ops.value(constant) - 1.0)
    linear_value_error = np.abs(ops.value(linear) - linear) / np.abs(linear).max()
    gradient_error = np.abs(ops.gradient(linear) - slope).max(axis=1) / np.abs(slope).max()
    print(
        f"\n{kernel.name}: constant value error interior {value_error[interior].max():.2e} "
        f"surface {value_error[~interior].max():.2e}; linear gradient error interior "
        f"{gradient_error[interior].max():.2e} surface {gradient_error[~interior].max():.2e}"
    )
    assert value_error[~interior].max() > 0.2  # not exact at the surface
    assert value_error[interior].max() < 0.1 * value_error[~interior].max()
    assert linear_value_error[interior].max() < 0.1 * linear_value_error[~interior].max()
    assert gradient_error[interior].max() < 0.5 * gradient_error[~interior].max()
    # The difference form makes the gradient of a constant vanish identically.
    assert np.abs(ops.gradient(constant)).max() < 1e-12


def test_sph_gradient_matches_brute_force_pair_sum():
    rng = np.random.default_rng(4)
    points = rng.uniform(0, 5, (60, 2))
    volumes = rng.uniform(0.5, 1.5, 60)
    h = 1.3
    f = rng.standard_normal(60)
    kernel = mf.kernels.CubicSpline()
    ops = SPH(kernel=kernel).operators(points, volumes, h)
    delta = points[:, None, :] - points[None, :, :]
    r = np.linalg.norm(delta, axis=-1)
    with np.errstate(invalid="ignore", divide="ignore"):
        unit = np.where(r[..., None] > 0, delta / r[..., None], 0.0)
    grad_w = kernel.radial_derivative(r, h, 2)[..., None] * unit
    expected = np.einsum("j,ija,ij->ia", volumes, grad_w, f[None, :] - f[:, None])
    np.testing.assert_allclose(ops.gradient(f), expected, atol=1e-12)
    np.testing.assert_allclose(ops.value(f), (kernel.value(r, h, 2) * volumes) @ f, atol=1e-12)


def test_many_fields_at_once_match_one_at_a_time():
    points, volumes, spacing = mf.verification.jittered_lattice(8, 2, seed=1)
    ops = MSPH(kernel=mf.kernels.WendlandC4()).operators(points, volumes, 1.6 * spacing)
    fields = np.random.default_rng(2).standard_normal((points.shape[0], 3))
    for name, shape in (("value", ()), ("gradient", (2,)), ("hessian", (2, 2))):
        together = getattr(ops, name)(fields)
        assert together.shape == (points.shape[0], *shape, 3)
        for k in range(3):
            np.testing.assert_allclose(together[..., k], getattr(ops, name)(fields[:, k]), atol=1e-14)


def test_sparse_matrix_equals_applied_operator():
    points, volumes, spacing = mf.verification.jittered_lattice(6, 3, seed=3)
    ops = MSPH(kernel=mf.kernels.QuinticSpline()).operators(points, volumes, 1.3 * spacing)
    f = np.random.default_rng(5).standard_normal(points.shape[0])
    np.testing.assert_allclose(ops.matrix("gradient", 2) @ f, ops.gradient(f)[:, 2], atol=1e-12)
    np.testing.assert_allclose(ops.matrix("hessian", 3) @ f, ops.hessian(f)[:, 0, 1], atol=1e-12)


def test_only_requested_derivatives_are_built():
    points, volumes, spacing = mf.verification.jittered_lattice(6, 2)
    ops = MSPH(kernel=mf.kernels.CubicSpline()).operators(points, volumes, 1.5 * spacing, derivatives=["gradient"])
    assert ops.derivatives == ("gradient",)
    assert ops.weights.shape[0] == 2
    with pytest.raises(UnsupportedDerivative, match="'hessian' was not built.*built: gradient"):
        ops.hessian(points[:, 0])
    full = MSPH(kernel=mf.kernels.CubicSpline()).operators(points, volumes, 1.5 * spacing)
    np.testing.assert_allclose(ops.gradient(points[:, 0] ** 2), full.gradient(points[:, 0] ** 2), atol=1e-13)


@pytest.mark.parametrize("builder_class", [CSPM, SPH])
def test_lower_order_builders_have_no_hessian(builder_class):
    points, volumes, spacing = mf.verification.jittered_lattice(5, 2)
    builder = builder_class(kernel=mf.kernels.CubicSpline())
    with pytest.raises(UnsupportedDerivative, match=f"{builder_class.__name__} gives derivatives up to order 1"):
        builder.operators(points, volumes, 1.5 * spacing, derivatives=("hessian",))
    ops = builder.operators(points, volumes, 1.5 * spacing)
    with pytest.raises(UnsupportedDerivative, match="'hessian' was not built"):
        ops.hessian(np.ones(points.shape[0]))


def _cloud_with_isolated_particle():
    points, volumes, spacing = mf.verification.jittered_lattice(6, 2, jitter=0.0)
    lonely = np.array([[5.0, 5.0]])  # far outside the lattice: only itself in its support
    return np.vstack([points, lonely]), np.append(volumes, volumes[0]), spacing


def test_singular_particle_is_reported_by_index_with_its_neighbour_count():
    points, volumes, spacing = _cloud_with_isolated_particle()
    with pytest.raises(IllConditionedMomentMatrix) as caught:
        MSPH(kernel=mf.kernels.RevisedGaussian()).operators(points, volumes, 1.5 * spacing)
    error = caught.value
    assert error.particles.tolist() == [points.shape[0] - 1]
    assert error.neighbor_counts.tolist() == [1]
    assert np.isinf(error.conditions[0])
    assert f"particle {points.shape[0] - 1} at (5.0, 5.0): 1 neighbours" in str(error)
    assert "fallback='cspm'" in str(error)


def test_collinear_support_is_ill_conditioned():
    """All neighbours on one line: the 2-D quadratic system is singular (a conic)."""
    points = np.column_stack([np.arange(10.0), np.zeros(10)])
    with pytest.raises(IllConditionedMomentMatrix):
        MSPH(kernel=mf.kernels.CubicSpline()).operators(points, np.ones(10), 1.5)


@pytest.mark.parametrize("fallback, expected_basis", [("cspm", "CSPM"), ("sph", "SPH")])
def test_opt_in_fallback_replaces_only_the_bad_particles(fallback, expected_basis):
    points, volumes, spacing = _cloud_with_isolated_particle()
    lonely = points.shape[0] - 1
    if fallback == "cspm":
        # CSPM needs three non-collinear neighbours: give the lonely particle two companions.
        points = np.vstack([points, [[5.0 + 0.5 * spacing, 5.0], [5.0, 5.0 + 0.5 * spacing]]])
        volumes = np.append(volumes, [volumes[0], volumes[0]])
    builder = MSPH(kernel=mf.kernels.RevisedGaussian(), fallback=fallback)
    ops = builder.operators(points, volumes, 1.5 * spacing)
    assert lonely in ops.fallback_particles
    assert ops.fallback_basis == expected_basis
    f = 2.0 + points[:, 0] - 3.0 * points[:, 1] + points[:, 0] * points[:, 1]
    good = np.setdiff1d(np.arange(points.shape[0]), ops.fallback_particles)
    np.testing.assert_allclose(ops.value(f)[good], f[good], rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(ops.hessian(f)[ops.fallback_particles], 0.0)
    if fallback == "cspm":
        linear = 2.0 + points[:, 0] - 3.0 * points[:, 1]
        np.testing.assert_allclose(ops.value(linear)[ops.fallback_particles], linear[ops.fallback_particles], rtol=1e-10, atol=1e-12)


def test_condition_numbers_are_modest_on_the_paper_lattice():
    points, volumes, spacing = mf.verification.rod_lattice()
    ops = MSPH(kernel=mf.kernels.RevisedGaussian()).operators(points, volumes, 1.5 * spacing)
    assert ops.condition.max() < 1e4


@pytest.mark.parametrize(
    "points, volumes, h, message",
    [
        (np.zeros(5), np.ones(5), 1.0, r"shape \(n, d\).*points\[:, None\]"),
        (np.zeros((5, 4)), np.ones(5), 1.0, r"d in 1..3, got \(5, 4\)"),
        (np.array([[0.0, 0.0], [np.nan, 1.0]]), np.ones(2), 1.0, r"particle 1 is at \[nan, 1.0\]"),
        (np.zeros((3, 2)), np.ones(4), 1.0, r"volumes must have shape \(3,\), got \(4,\)"),
        (np.zeros((3, 2)), np.array([1.0, -2.0, 1.0]), 1.0, r"particle 1 has volume -2.0"),
        (np.zeros((3, 2)), np.ones(3), np.array([1.0, 1.0, 0.0]), r"particle 2 has 0.0"),
        (np.zeros((3, 2)), np.ones(3), np.ones(2), r"smoothing_length must be a scalar or have shape \(3,\)"),
    ],
)
def test_bad_cloud_names_the_bad_value(points, volumes, h, message):
    with pytest.raises(ValueError, match=message):
        SPH(kernel=mf.kernels.CubicSpline()).operators(points, volumes, h)


def test_bad_field_and_bad_options_name_the_bad_value():
    points, volumes, spacing = mf.verification.jittered_lattice(4, 2)
    ops = SPH(kernel=mf.kernels.CubicSpline()).operators(points, volumes, 1.5 * spacing)
    with pytest.raises(ValueError, match=r"field must have shape \(25,\) or \(25, k\), got \(24,\)"):
        ops.value(np.ones(24))
    field = np.ones(25)
    field[7] = np.inf
    with pytest.raises(ValueError, match="not finite at particle 7"):
        ops.value(field)
    with pytest.raises(ValueError, match="unknown derivative 'laplacian'"):
        SPH(kernel=mf.kernels.CubicSpline()).operators(points, volumes, 1.0, derivatives=["laplacian"])
    with pytest.raises(ValueError, match=r"fallback must be None or one of \('sph',\), got 'cspm'"):
        CSPM(kernel=mf.kernels.CubicSpline(), fallback="cspm")
    with pytest.raises(ValueError, match="max_condition must be a finite number above 1, got 0.5"):
        MSPH(kernel=mf.kernels.CubicSpline(), max_condition=0.5)
    with pytest.raises(TypeError, match="kernel"):
        MSPH(kernel="cubic_spline")


def test_builders_are_frozen_values():
    builder = MSPH(kernel=mf.kernels.CubicSpline())
    assert builder == MSPH(kernel=mf.kernels.CubicSpline())
    with pytest.raises(AttributeError):
        builder.max_condition = 10.0
