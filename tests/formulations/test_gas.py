"""The compiled gas step of the total-Lagrangian formulation gives the generic path's answer
step by step, to round-off, in every one-dimensional geometry and with every optional
component it takes; other scenes take the generic path, and the reason is named."""

from __future__ import annotations

import numpy as np
import pytest
from attrs import frozen
from hypothesis import given, settings
from hypothesis import strategies as st

import meshfree as mf
from meshfree.formulations.gas import GasWorkspace, compiled_gas_step_refusal

GEOMETRIES = {"planar": lambda: mf.geometry.Planar(dimension=1), "cylindrical": mf.geometry.CylindricalRadial,
              "spherical": mf.geometry.SphericalRadial}


def _scene(geometry="cylindrical", *, compiled=True, viscosity=True, smoothing="deposit", seed=0, particles=60,
           material=None, balance=None, smoother=None, failure_directory="."):
    """Noh's gas with random perturbations: nearly cold, converging at about unit speed, on
    a jittered cloud; it shocks at the axis, so that the viscosity and the smoothing act."""
    rng = np.random.default_rng(seed)
    geometry_object = GEOMETRIES[geometry]() if isinstance(geometry, str) else geometry
    radius = np.linspace(0.0, 1.0, particles)
    spacing = radius[1] - radius[0]
    points = radius + 0.2 * spacing * rng.uniform(-1.0, 1.0, particles) * (radius > 0) * (radius < 1)
    velocity = np.where(radius > 0.0, -1.0 + 0.05 * rng.standard_normal(particles), 0.0)
    smoother = smoother or {
        "deposit": mf.smoothers.ConservativeSmoothing(coefficient=0.3, fields=("velocity",), conserve_energy=True),
        "plain": mf.smoothers.ConservativeSmoothing(coefficient=0.2, fields=("velocity",)),
        None: None,
    }[smoothing]
    if balance is None:
        balance = mf.balance.BalanceLaws(artificial_viscosity=mf.dissipation.CompressionViscosity() if viscosity else None)
    return mf.Simulation(
        initial={"position": points[:, None], "velocity": velocity[:, None],
                 "mass": geometry_object.lattice_volumes(radius[:, None], spacing, [0.0], [1.0]),
                 "density": np.ones(particles), "specific_energy": 1e-3 * rng.uniform(size=particles),
                 "smoothing_length": 1.5 * spacing},
        geometry=geometry_object, basis=mf.basis.MSPH(kernel=mf.kernels.RevisedGaussian()),
        material=material or mf.materials.IdealGas(),
        formulation=mf.formulations.TotalLagrangian(balance=balance, compiled=compiled),
        boundaries=[mf.boundaries.SymmetryAxis(mirror=geometry_object.curved_directions > 0)], smoother=smoother,
        failure_directory=failure_directory,
    )


@frozen(kw_only=True)
class NumpyCompressionViscosity(mf.dissipation.CompressionViscosity):
    """Its own numpy ``viscous_pressure`` below the kernel's class: the kernel is not its law."""

    def viscous_pressure(self, state, kinematics):
        return super().viscous_pressure(state, kinematics)


@frozen(kw_only=True)
class StiffenedGasEOS(mf.eos.EOS):
    """A user's EOS with a kernel: P = (gamma - 1) rho e - gamma p_inf (Harlow & Amsden 1971)."""

    gamma: float = 1.4
    stiffness: float = 1e-4  # p_inf
    reads = frozenset({"density", "specific_energy"})

    @staticmethod
    def state_kernel(density, specific_energy, parameters):
        gamma, stiffness = parameters
        pressure = (gamma - 1.0) * density * specific_energy - gamma * stiffness
        modulus = gamma * (pressure + stiffness)
        return pressure, modulus, np.sqrt(max(modulus / density, 0.0))

    @property
    def kernel_parameters(self):
        return (self.gamma, self.stiffness)

    def pressure(self, density, specific_energy):
        return (self.gamma - 1.0) * density * specific_energy - self.gamma * self.stiffness

    def sound_speed(self, density, specific_energy):
        return np.sqrt(np.maximum(self.gamma * (self.pressure(density, specific_energy) + self.stiffness) / density, 0.0))


@frozen(kw_only=True)
class VelocityRelaxation(mf.smoothers.Smoother):
    """A user's smoother, not a `ConservativeSmoothing`: the Shepard relaxation of the velocity
    alone, written with the derivatives' average, that declares ``velocity_relaxation``."""

    coefficient: float = 0.25
    reads = frozenset({"position", "mass", "density", "smoothing_length", "velocity"})
    writes = frozenset({"velocity"})

    @property
    def velocity_relaxation(self):
        return (self.coefficient, False)

    def apply(self, state, derivatives):
        state.velocity += self.coefficient * (derivatives.shepard_average(state.velocity, vector=True) - state.velocity)


@frozen(kw_only=True)
class DampedSmoothing(mf.smoothers.ConservativeSmoothing):
    """`ConservativeSmoothing` with its own ``apply`` below it: the relaxation it declares is
    not its law any more."""

    def apply(self, state, derivatives):
        super().apply(state, derivatives)
        state.velocity *= 0.999


@frozen
class BentPlanar(mf.geometry.Planar):
    """A planar line with its own divergence: the standard curvature is not its arithmetic."""

    def divergence(self, vector, gradient, points, on_axis):
        return super().divergence(vector, gradient, points, on_axis) + 0.0


@frozen
class NamedSphere(mf.geometry.SphericalRadial):
    """A spherical geometry that changes none of its arithmetic: it keeps the claim."""


def test_a_users_smoother_and_geometry_run_the_compiled_step_by_contract_not_by_type():
    """A smoother that is no `ConservativeSmoothing` but declares its ``velocity_relaxation``,
    on a subclass of a radial geometry: the compiled step runs them and gives the generic
    path's answer; a subclass that overrides ``apply`` or ``divergence`` is refused by name.
    Cannot detect: a user's declaration that does not match its own numpy method (the step
    trusts it; the comparison below is what a user would run to find out)."""
    options = dict(geometry=NamedSphere(), smoother=VelocityRelaxation())
    compiled, generic = _scene(**options), _scene(compiled=False, **options)
    assert isinstance(compiled.workspace, GasWorkspace)
    for simulation in (compiled, generic):
        simulation.run(1.0, max_steps=30, progress=False)
    for name, values in generic.state.arrays.items():
        scale = max(float(np.abs(values).max()), 1e-300)
        assert np.abs(compiled.state.arrays[name] - values).max() <= 1e-11 * scale, name
    for change, reason in [(dict(smoother=DampedSmoothing(coefficient=0.3, fields=("velocity",))),
                            "DampedSmoothing gives no velocity_relaxation for its own apply"),
                           (dict(smoother=mf.smoothers.ConservativeSmoothing(coefficient=0.3, fields=("velocity", "specific_energy"))),
                            "ConservativeSmoothing gives no velocity_relaxation"),
                           (dict(geometry=BentPlanar(dimension=1)), "does not declare standard_curvature")]:
        simulation = _scene(**change)
        assert type(simulation.workspace).__name__ == "CollocationWorkspace", change
        refusal = compiled_gas_step_refusal(simulation.formulation, simulation.state, simulation.geometry,
                                            simulation.material, simulation.smoother, simulation.boundaries)
        assert reason in refusal


def _run(simulation, steps):
    """Run ``steps`` steps; a run that goes unstable (the paper's configuration without a
    viscosity reaches the axis) returns what stopped it."""
    try:
        simulation.run(1.0, max_steps=steps, progress=False)
    except mf.simulation.SimulationUnstable as error:
        return (error.step, error.particle, error.field)
    return None


@pytest.fixture(scope="module")
def failure_directory(tmp_path_factory):
    return tmp_path_factory.mktemp("unstable")


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 10_000), geometry=st.sampled_from(sorted(GEOMETRIES)), viscosity=st.booleans(),
       smoothing=st.sampled_from(["deposit", "plain", None]), steps=st.integers(1, 40))
def test_the_compiled_step_is_the_generic_step_to_round_off(seed, geometry, viscosity, smoothing, steps,
                                                            failure_directory):
    """Both paths take the same steps and stop, if they stop, at the same step and particle."""
    options = dict(viscosity=viscosity, smoothing=smoothing, seed=seed, failure_directory=failure_directory)
    compiled, generic = _scene(geometry, **options), _scene(geometry, compiled=False, **options)
    assert isinstance(compiled.workspace, GasWorkspace)
    assert not isinstance(generic.workspace, GasWorkspace)
    assert _run(compiled, steps) == _run(generic, steps)
    assert compiled.state.step == generic.state.step
    for name, values in generic.state.arrays.items():
        scale = max(float(np.abs(values).max()), 1e-300)
        assert np.abs(compiled.state.arrays[name] - values).max() <= 1e-11 * scale, name
    for name, value in generic.energy_account().items():
        assert compiled.energy_account()[name] == pytest.approx(value, rel=1e-11, abs=1e-14), name
    # What components read between steps is the generic path's too.
    assert np.allclose(compiled.workspace.divergence, generic.workspace.divergence, rtol=1e-11, atol=1e-12)
    assert np.allclose(compiled.workspace.derivatives.deformation_gradient,
                       generic.workspace.derivatives.deformation_gradient, rtol=1e-12)


def test_noh_runs_the_compiled_step_and_keeps_the_energy_of_the_generic_one():
    from meshfree.problems import noh

    simulation = noh.build(particles=100)
    assert isinstance(simulation.workspace, GasWorkspace)
    simulation.run(0.1, progress=False)
    assert abs(simulation.energy_account()["error"]) < 0.01


@pytest.mark.parametrize("change, reason", [
    (dict(balance=mf.balance.BalanceLaws(heat_conduction=mf.dissipation.ArtificialHeatConduction())), "heat conduction"),
    (dict(balance=mf.balance.BalanceLaws(energy=False)), "energy balance is off"),
    (dict(balance=mf.balance.BalanceLaws(artificial_viscosity=NumpyCompressionViscosity())),
     "NumpyCompressionViscosity gives no pressure_kernel"),
])
def test_scenes_the_compiled_step_does_not_cover_take_the_generic_path(change, reason):
    simulation = _scene(**change)
    assert type(simulation.workspace).__name__ == "CollocationWorkspace"
    refusal = compiled_gas_step_refusal(simulation.formulation, simulation.state, simulation.geometry,
                                        simulation.material, simulation.smoother, simulation.boundaries)
    assert reason in refusal


def test_a_component_that_keeps_the_scene_off_the_compiled_step_is_named_in_the_summary():
    """A viscosity without a pressure kernel runs the generic path, and says so; a scene the
    compiled step does not fit for its own reasons (heat conduction) gives no such warning."""
    from meshfree.accounts import accounts

    slow = _scene(balance=mf.balance.BalanceLaws(artificial_viscosity=NumpyCompressionViscosity()))
    (warning,) = [text for text in accounts(slow)["warnings"] if "compiled gas step" in text]
    assert "NumpyCompressionViscosity gives no pressure_kernel" in warning
    other = _scene(balance=mf.balance.BalanceLaws(heat_conduction=mf.dissipation.ArtificialHeatConduction()))
    assert not [text for text in accounts(other)["warnings"] if "compiled gas step" in text]
    assert not [text for text in accounts(_scene())["warnings"] if "compiled gas step" in text]


def test_a_gas_on_a_users_eos_runs_the_compiled_step_as_the_generic_one():
    """The compiled step takes any material without strength; a user's EOS with a kernel runs
    in it (compiled, `meshfree.specialise`) and agrees with the generic path on its numpy
    methods."""
    material = mf.materials.IdealGas(eos=StiffenedGasEOS())
    compiled, generic = _scene(material=material), _scene(material=material, compiled=False)
    assert isinstance(compiled.workspace, GasWorkspace)
    assert mf.materials.slow_components(material) == []
    for simulation in (compiled, generic):
        simulation.run(1.0, max_steps=30, progress=False)
    for name, values in generic.state.arrays.items():
        scale = max(float(np.abs(values).max()), 1e-300)
        assert np.abs(compiled.state.arrays[name] - values).max() <= 1e-11 * scale, name


def test_a_folded_neighbourhood_is_reported_by_the_compiled_step():
    """Particles 16-25 in reverse order: dx/dX < 0 there."""
    simulation = _scene(smoothing=None)
    state = simulation.state
    state.position[16:26, 0] = state.position[16:26, 0][::-1].copy()
    simulation.workspace.prepare(state)
    found = simulation.workspace.problem(state)
    assert found is not None and found[1] == "deformation gradient" and found[0] in range(15, 27)
    assert "det F" in found[2]


def test_the_switch_must_be_a_boolean():
    with pytest.raises(TypeError, match="TotalLagrangian.compiled must be True or False, got 'yes'"):
        mf.formulations.TotalLagrangian(compiled="yes")
