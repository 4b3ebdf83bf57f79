"""The derivatives problem: relative errors of the gradient and the Hessian on jittered clouds."""

from __future__ import annotations

import json

import numpy as np
import pytest

from meshfree.cli import main
from meshfree.problems import derivatives


def _order(basis, name, resolutions=(10, 20, 40)):
    errors = [derivatives.case({"basis": basis, "resolution": n})[name] for n in resolutions]
    return -np.polyfit(np.log(resolutions), np.log(errors), 1)[0], errors


def test_msph_gradient_is_second_order_and_its_hessian_first_order():
    gradient, _ = _order("msph", "gradient_error")
    hessian, _ = _order("msph", "hessian_error")
    assert 1.6 < gradient < 2.4
    assert 0.6 < hessian < 1.4


def test_cspm_gradient_of_the_gradient_does_not_converge_and_sph_gradient_neither():
    # The surface rows of CSPM's first-order operator are exact for linear fields only, so the
    # gradient applied twice has an O(1) error at the free edges; SPH lacks even that.
    hessian, errors = _order("cspm", "hessian_error")
    assert abs(hessian) < 0.3 and min(errors) > 0.2
    gradient, errors = _order("sph", "gradient_error")
    assert abs(gradient) < 0.3 and min(errors) > 0.4


def test_unknown_parameters_and_a_coarse_resolution_are_refused():
    with pytest.raises(ValueError, match="unknown parameters of the derivatives problem: \\['jiter'\\]"):
        derivatives.case({"resolution": 10, "jiter": 0.1})
    with pytest.raises(ValueError, match="resolution must be an integer of at least 4, got 3"):
        derivatives.case({"resolution": 3})


def test_the_command_writes_the_errors_of_its_configuration(tmp_path, capsys):
    assert main(["derivatives", "--basis", "cspm", "--resolution", "20", "--output", str(tmp_path)]) == 0
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["hessian_from"] == "gradient of the gradient"
    direct = derivatives.case({"basis": "cspm", "resolution": 20})
    assert summary["gradient_error"] == pytest.approx(direct["gradient_error"], rel=1e-12)
    assert "max relative error" in capsys.readouterr().out
