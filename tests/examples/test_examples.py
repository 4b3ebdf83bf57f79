"""Every example runs, on a small problem, with an assertion on what it shows."""

from __future__ import annotations

import runpy
from pathlib import Path

import numpy as np

import meshfree as mf

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


def test_free_surface_example_shows_msph_exact_and_sph_not(capsys):
    example = runpy.run_path(str(EXAMPLES / "basis" / "derivatives_near_a_free_surface.py"))
    points, volumes, h, builders = example["build"](kernel=mf.kernels.WendlandC4(), particles_per_side=12)
    f = points[:, 0] * points[:, 1]
    msph, _, sph = (b.operators(points, volumes, h) for b in builders)
    assert np.abs(msph.hessian(f)[:, 0, 1] - 1.0).max() < 1e-8
    assert np.abs(sph.value(f) - f).max() > 1e-2
    example["main"](particles_per_side=10)
    assert "MSPH  value" in capsys.readouterr().out


def test_noh_example_composes_and_takes_steps():
    example = runpy.run_path(str(EXAMPLES / "gas" / "noh_cylindrical.py"))
    simulation = example["build"](particles=60, kernel=mf.kernels.WendlandC4())
    simulation.run(1.0, max_steps=2, progress=False)
    assert simulation.state.step == 2
    assert "deviatoric_stress" not in simulation.state and "temperature" not in simulation.state
    assert np.all(simulation.state.density >= 1.0)  # the gas only compresses at first


def test_taylor_example_composes_and_takes_steps():
    example = runpy.run_path(str(EXAMPLES / "solid" / "taylor_impact.py"))
    simulation = example["build"](radial_particles=5, kernel="wendland_c4")
    simulation.run(1.0, max_steps=3, progress=False)
    assert simulation.state.step == 3
    assert "specific_energy" not in simulation.state  # an adiabatic solid carries no energy equation
    assert simulation.state.plastic_strain.max() > 0.0  # the impact face yields at once at 181 m/s


def test_the_example_material_of_your_own_runs_with_its_energy_accounted():
    example = runpy.run_path(str(EXAMPLES / "solid" / "taylor_impact.py"))
    steel = example["PerfectlyPlastic"](eos=mf.eos.LinearBulk(bulk_modulus=169.1e9, reference_density=7830.0),
                                        shear_modulus=82.9e9, yield_stress=1e9, specific_heat=460.0)
    simulation = example["build"](radial_particles=5, material=steel)
    simulation.run(5e-6, progress=False)
    energy = simulation.energy_account()
    assert abs(energy["error"]) < 5e-3 and energy["plastic_work"] > 0.1 * energy["initial"]
    # No hardening: the equivalent stress never exceeds the constant yield stress.
    stress = simulation.state.deviatoric_stress
    assert np.sqrt(1.5 * np.einsum("nij,nij->n", stress, stress)).max() <= 1e9 * (1 + 1e-9)


def test_the_parallel_example_gives_the_answer_of_simulation_run():
    """The example's run (here on one process; `mpiexec -n 2` runs it on two, which
    tests/parallel checks for the scenes) ends where `Simulation.run` of the same scene does."""
    from meshfree.parallel import SingleProcess

    example = runpy.run_path(str(EXAMPLES / "solid" / "taylor_parallel.py"))
    simulation, _ = example["main"](particles=5, end_time=4e-6, communicator=SingleProcess())
    alone = example["build"](particles=5, end_time=4e-6)
    alone.run(4e-6, progress=False)
    assert type(simulation.material).__name__ == "PerfectlyPlastic"
    assert simulation.state.step == alone.state.step > 0
    for name, values in alone.state.arrays.items():
        np.testing.assert_array_equal(simulation.state.arrays[name], values, err_msg=name)
