"""Observed convergence orders of MSPH and CSPM under refinement (measured, not assumed)."""

from __future__ import annotations

import numpy as np
import pytest

import meshfree as mf
from meshfree.verification import SmoothField, convergence_study

# Expected orders for Taylor terms kept through order n: value n + 1, gradient n, Hessian
# n - 1 (msph-method.md, "Consistency"); the windows allow for pre-asymptotic scatter.
EXPECTED = {
    "MSPH": {"value": (2.5, 3.6), "gradient": (1.7, 2.4), "hessian": (0.8, 1.4)},
    "CSPM": {"value": (1.7, 2.4), "gradient": (0.8, 1.4)},
}


@pytest.mark.parametrize("builder_class", [mf.basis.MSPH, mf.basis.CSPM])
@pytest.mark.parametrize("dim, resolutions", [(1, (20, 40, 80, 160)), (2, (10, 20, 40, 80)), (3, (6, 9, 12, 16))])
def test_observed_orders(builder_class, dim, resolutions):
    study = convergence_study(builder_class(kernel=mf.kernels.RevisedGaussian()), dim=dim, resolutions=resolutions)
    print("\n" + study.table())
    for derivative, (low, high) in EXPECTED[study.basis].items():
        assert low < study.observed_order[derivative] < high, (derivative, study.observed_order)


def test_sph_does_not_converge_at_fixed_smoothing_ratio():
    """With h a fixed multiple of the spacing SPH's error at a free surface does not shrink."""
    study = convergence_study(mf.basis.SPH(kernel=mf.kernels.RevisedGaussian()), dim=2, resolutions=(10, 20, 40))
    assert abs(study.observed_order["value"]) < 0.5


def test_smooth_field_derivatives_match_finite_differences():
    field = SmoothField()
    x = np.array([[0.3, 0.7, 0.2]])
    eps = 1e-6
    for a in range(3):
        step = np.zeros(3)
        step[a] = eps
        fd = (field.value(x + step) - field.value(x - step)) / (2 * eps)
        assert fd[0] == pytest.approx(field.gradient(x)[0, a], rel=1e-7)
        fd2 = (field.gradient(x + step) - field.gradient(x - step)) / (2 * eps)
        np.testing.assert_allclose(fd2[0], field.hessian(x)[0, :, a], rtol=1e-6)
