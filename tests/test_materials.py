"""The Johnson-Cook material update alone, against closed-form elastic-plastic answers."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import meshfree as mf
from meshfree.particles import ParticleState

MU = 80e9


def _material(**overrides):
    values = dict(
        eos=mf.eos.LinearBulk(bulk_modulus=160e9, reference_density=7800.0), shear_modulus=MU,
        yield_stress=800e6, hardening_modulus=0.0, hardening_exponent=1.0, strain_rate_coefficient=0.0,
        thermal_exponent=1.0, melt_temperature=1800.0, specific_heat=460.0,
        taylor_quinney=0.0,  # isothermal, so that the closed forms hold
    )
    values.update(overrides)
    return mf.materials.JohnsonCook(**values)


def _state(n=1, temperature=293.0):
    state = ParticleState.allocate(
        {"density", "pressure", "sound_speed", "deviatoric_stress", "plastic_strain", "temperature", "plastic_work"},
        particle_count=n, dim=2,
    )
    state.fill({"density": 7800.0, "temperature": temperature})
    return state


def _drive(material, state, gradient, dt, steps):
    gradient = np.broadcast_to(gradient, (state.particle_count, 3, 3))
    for _ in range(steps):
        material.return_map(state, gradient, dt)


def _equivalent(stress):
    return np.sqrt(1.5 * np.einsum("nij,nij->n", stress, stress))


def test_uniaxial_strain_follows_the_closed_form():
    """D = diag(e', 0, 0): elastic S_xx = 4/3 mu e, S_eq = 2 mu e until yield; then S_eq = A
    and eps_p = 2/3 e - A / (3 mu) (perfect plasticity)."""
    material, state = _material(), _state()
    rate, dt = 1e3, 1e-8
    gradient = np.diag([rate, 0.0, 0.0])
    yield_strain = 800e6 / (2 * MU)
    steps_elastic = int(0.5 * yield_strain / (rate * dt))
    _drive(material, state, gradient, dt, steps_elastic)
    strain = steps_elastic * rate * dt
    assert state.deviatoric_stress[0, 0, 0] == pytest.approx(4 / 3 * MU * strain, rel=1e-12)
    assert state.deviatoric_stress[0, 1, 1] == pytest.approx(-2 / 3 * MU * strain, rel=1e-12)
    assert state.plastic_strain[0] == 0.0
    _drive(material, state, gradient, dt, 3 * steps_elastic)
    strain = 4 * steps_elastic * rate * dt
    assert _equivalent(state.deviatoric_stress)[0] == pytest.approx(800e6, rel=1e-12)
    assert state.plastic_strain[0] == pytest.approx(2 / 3 * strain - 800e6 / (3 * MU), rel=1e-9)


def test_pure_shear_follows_the_closed_form():
    """D_xy = g'/2, no spin: S_xy = mu g elastically, then sqrt(3) S_xy = A."""
    material, state = _material(), _state()
    rate, dt = 1e3, 1e-8
    gradient = np.array([[0.0, 0.5 * rate, 0.0], [0.5 * rate, 0.0, 0.0], [0.0, 0.0, 0.0]])
    _drive(material, state, gradient, dt, 100)
    assert state.deviatoric_stress[0, 0, 1] == pytest.approx(MU * 100 * rate * dt, rel=1e-12)
    _drive(material, state, gradient, dt, 2000)
    assert state.deviatoric_stress[0, 0, 1] == pytest.approx(800e6 / np.sqrt(3), rel=1e-12)
    shear = 2100 * rate * dt
    assert state.plastic_strain[0] == pytest.approx((shear - 800e6 / (np.sqrt(3) * MU)) / np.sqrt(3), rel=1e-9)


def test_linear_hardening_matches_the_integrated_answer():
    """sigma_Y = A + B eps_p in uniaxial strain: d eps_p = (2/3 de) / (1 + B / (3 mu)) after yield
    (the explicit return lags by one step, O(dt))."""
    material, state = _material(hardening_modulus=2e9, hardening_exponent=1.0), _state()
    rate, dt, steps = 1e3, 1e-8, 3000
    _drive(material, state, np.diag([rate, 0.0, 0.0]), dt, steps)
    strain = steps * rate * dt
    expected = (2 / 3 * strain - 800e6 / (3 * MU)) / (1 + 2e9 / (3 * MU))
    assert state.plastic_strain[0] == pytest.approx(expected, rel=2e-3)


@st.composite
def _strain_path(draw):
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    n = draw(st.integers(1, 20))
    gradient = rng.standard_normal((n, 3, 3)) * draw(st.floats(1.0, 1e5))
    dt = draw(st.floats(1e-9, 1e-6))
    steps = draw(st.integers(1, 30))
    temperature = rng.uniform(293.0, 1500.0, n)
    return gradient, dt, steps, temperature


@settings(max_examples=60)
@given(path=_strain_path())
def test_yield_surface_is_never_exceeded_and_plastic_strain_never_decreases(path):
    gradient, dt, steps, temperature = path
    material = mf.materials.JohnsonCook.low_strength_4340_steel()
    state = _state(gradient.shape[0], temperature)
    for _ in range(steps):
        before = state.plastic_strain.copy()
        strain_rate = 0.5 * (gradient + np.swapaxes(gradient, 1, 2))
        deviatoric = strain_rate - np.trace(strain_rate, axis1=1, axis2=2)[:, None, None] / 3 * np.eye(3)
        rate = np.sqrt(2 / 3 * np.einsum("nij,nij->n", deviatoric, deviatoric))
        surface = material.flow_stress(state.plastic_strain, rate, state.temperature)
        material.return_map(state, gradient, dt)
        assert np.all(_equivalent(state.deviatoric_stress) <= surface * (1 + 1e-12))
        assert np.all(state.plastic_strain >= before)
        scale = max(np.abs(state.deviatoric_stress).max(), 1.0)
        np.testing.assert_allclose(np.trace(state.deviatoric_stress, axis1=1, axis2=2), 0.0, atol=1e-13 * scale)


def test_rigid_rotation_leaves_the_invariants_unchanged():
    """A stressed state spun through a quarter turn: J2 and det(S) are unchanged and the
    tensor is rotated (objectivity of the Hughes-Winget integration of the Jaumann rate)."""
    material, state = _material(), _state()
    state.deviatoric_stress[0] = np.array([[300e6, 100e6, 0.0], [100e6, -100e6, 50e6], [0.0, 50e6, -200e6]])
    start = state.deviatoric_stress[0].copy()
    omega, steps = 1e4, 500
    dt = 0.5 * np.pi / omega / steps
    spin = np.array([[0.0, -omega, 0.0], [omega, 0.0, 0.0], [0.0, 0.0, 0.0]])
    _drive(material, state, spin, dt, steps)
    final = state.deviatoric_stress[0]
    assert _equivalent(final[None])[0] == pytest.approx(_equivalent(start[None])[0], rel=1e-12)
    assert np.linalg.det(final) == pytest.approx(np.linalg.det(start), rel=1e-10)
    assert state.plastic_strain[0] == 0.0
    # The rotation is rigid: the principal values are those of the start.
    np.testing.assert_allclose(np.linalg.eigvalsh(final), np.linalg.eigvalsh(start), rtol=1e-10)


def _full_state(n=1, temperature=293.0, density=7800.0):
    state = ParticleState.allocate(
        {"mass", "density", "pressure", "sound_speed", "deviatoric_stress", "plastic_strain", "temperature",
         "plastic_work", "flow_work"}, particle_count=n, dim=2,
    )
    state.fill({"mass": 1.0, "density": density, "temperature": temperature})
    return state


def _update(material, state, gradient, dt, steps):
    """The whole material update (`J2Plasticity.update`: return map, then the flow work)
    under a constant velocity gradient, at a constant density."""
    full = np.ascontiguousarray(np.broadcast_to(gradient, (state.particle_count, 3, 3)))
    kinematics = mf.materials.Kinematics(velocity_gradient=full[:, :2, :2], full_velocity_gradient=full,
                                         divergence=np.zeros(state.particle_count), on_axis=None)
    for _ in range(steps):
        material.update(state, kinematics, dt)


def _johnson_cook_uniaxial_strain(material, strain):
    """Closed form of uniaxial strain e (D = diag(e', 0, 0), isothermal, constant rate): the
    equivalent deviatoric strain 2/3 e splits into eps_p and the elastic S_eq / (3 mu), with
    S_eq = sigma_Y(eps_p) of eq. 3.7 written out here, not taken from the material."""
    from scipy.optimize import brentq

    assert material.strain_rate_coefficient == 0.0 and material.taylor_quinney == 0.0

    def flow(plastic):
        return material.yield_stress + material.hardening_modulus * plastic ** material.hardening_exponent

    plastic = brentq(lambda value: value + flow(value) / (3.0 * material.shear_modulus) - 2.0 / 3.0 * strain, 0.0, strain)
    return plastic, flow(plastic)


def _hardening_steel(**overrides):
    return _material(yield_stress=792e6, hardening_modulus=510e6, hardening_exponent=0.26, **overrides)


@pytest.mark.parametrize("kind, passes", [(None, True), ("flow_stress", False)])
def test_johnson_cook_hardening_follows_the_closed_form_in_uniaxial_strain(kind, passes):
    """Uniaxial strain to e = 0.3 at 1e4/s: S_eq and eps_p against `_johnson_cook_uniaxial_strain`
    (the explicit return lags by a step: measured 5.2e-6 in S_eq and 1.3e-7 in eps_p at dt = 2 ns). A flow stress
    10 % high (`tests/broken_materials.py`) is 10 % off and fails. Cannot detect: an error in the
    rate or temperature terms (the path is isothermal at a constant rate, C = 0)."""
    from tests.broken_materials import broken

    material = _hardening_steel()
    if kind is not None:
        material = broken(kind, material)
    state = _full_state()
    rate, dt, steps = 1e4, 2e-9, 15000
    _update(material, state, np.diag([rate, 0.0, 0.0]), dt, steps)
    plastic, stress = _johnson_cook_uniaxial_strain(_hardening_steel(), rate * dt * steps)
    mismatch = abs(_equivalent(state.deviatoric_stress)[0] / stress - 1.0)
    if passes:
        assert mismatch < 1.5e-5
        assert state.plastic_strain[0] == pytest.approx(plastic, rel=5e-7)
    else:
        assert mismatch > 0.05


def _plastic_work_gap(material, dt, strain=0.2, rate=2e4):
    """Uniaxial strain at a constant rate to ``strain``: the relative gap between the booked
    plastic work (the remainder of the stress power) and sum sigma_Y d eps_p / rho."""
    state = _full_state()
    steps = int(round(strain / (rate * dt)))
    _update(material, state, np.diag([rate, 0.0, 0.0]), dt, steps)
    accounts = material.plastic_work_accounts(state)
    return accounts["gap"] / accounts["remainder"]


def test_the_two_plastic_work_accounts_converge_at_first_order_in_dt():
    """The booked plastic work and sigma_Y d eps_p (`J2Plasticity`, eq. 3.5) differ by the
    rectangle rule's error: the gap falls with dt at an observed order near 1 (measured
    gaps 1.8e-4, 8.7e-5, 4.5e-5, 2.3e-5 of the plastic work at dt = 16, 8, 4, 2 ns: orders
    1.07, 0.95, 0.99). Cannot
    detect: an error common to both (a wrong flow stress, see the closed-form test)."""
    material = _hardening_steel(strain_rate_coefficient=0.014, taylor_quinney=1.0)
    steps = np.array([16e-9, 8e-9, 4e-9, 2e-9])
    gaps = np.array([abs(_plastic_work_gap(material, dt)) for dt in steps])
    orders = np.log(gaps[:-1] / gaps[1:]) / np.log(2.0)
    assert np.all((orders > 0.8) & (orders < 1.2)), (gaps, orders)
    assert gaps[-1] < 5e-5


def test_a_reported_plastic_strain_ten_percent_off_its_return_map_opens_the_gap():
    """The same path, with the plastic strain reported 10 % above the return map's
    (`tests/broken_materials.py`): the booked plastic work is unchanged (the energy account
    still closes), but sigma_Y d eps_p is 10 % high, at every dt (measured 0.1001, 0.1000)."""
    from tests.broken_materials import broken

    material = broken("plastic_strain", _hardening_steel(strain_rate_coefficient=0.014, taylor_quinney=1.0))
    for dt in (8e-9, 2e-9):
        assert abs(_plastic_work_gap(material, dt)) > 0.05


def test_adiabatic_heating_softens_as_the_closed_form():
    """Perfect plasticity with linear thermal softening (B = 0, m = 1), all the plastic work
    heat (beta = 1): dT = sigma_Y d eps_p / (rho C) with sigma_Y = A (1 - T*) integrates to
    T - T_r = (T_m - T_r)(1 - exp(-A eps_p / (rho C (T_m - T_r)))). Checked at the material's
    own plastic strain (the closed-form test above checks that), within 2e-3 of the rise.
    Cannot detect: a wrong rate term (C = 0)."""
    material = _material(taylor_quinney=1.0, melt_temperature=1800.0)
    state = _full_state()
    _update(material, state, np.diag([2e4, -1e4, -1e4]), 1e-8, 6000)
    plastic = state.plastic_strain[0]
    assert plastic > 1.0
    span = 1800.0 - 293.0
    expected = span * (1.0 - np.exp(-800e6 * plastic / (7800.0 * 460.0 * span)))
    assert state.temperature[0] - 293.0 == pytest.approx(expected, rel=2e-3)


def test_flow_stress_rises_with_strain_and_rate_and_falls_with_temperature():
    steel = mf.materials.JohnsonCook.low_strength_4340_steel()
    flow = lambda e, r, t: float(steel.flow_stress(np.array([e]), np.array([r]), np.array([t]))[0])
    assert flow(0.0, 1.0, 293.0) == pytest.approx(792e6)
    assert flow(0.5, 1.0, 293.0) > flow(0.1, 1.0, 293.0)
    assert flow(0.1, 1e4, 293.0) > flow(0.1, 1.0, 293.0)
    assert flow(0.1, 0.01, 293.0) == flow(0.1, 1.0, 293.0)  # rates below the reference clamp
    assert flow(0.1, 1.0, 600.0) < flow(0.1, 1.0, 293.0)
    assert flow(0.1, 1.0, 1293.0) == 0.0 and flow(0.1, 1.0, 2000.0) == 0.0  # T* clamped to 1
    assert flow(0.1, 1.0, 200.0) == flow(0.1, 1.0, 293.0)  # T* clamped to 0


def test_material_parameters_are_validated():
    with pytest.raises(ValueError, match="melt_temperature=200.0 K must exceed room_temperature=293.0 K"):
        mf.materials.JohnsonCook.low_strength_4340_steel(melt_temperature=200.0)
    with pytest.raises(ValueError, match="shear_modulus"):
        mf.materials.JohnsonCook.low_strength_4340_steel(shear_modulus=-1.0)


@settings(max_examples=50, deadline=None)
@given(seed=st.integers(0, 10_000), dt=st.floats(1e-10, 1e-6))
def test_in_plane_trial_stress_equals_the_general_update(seed, dt):
    """The planar fast path of the Jaumann trial stress (no out-of-plane shear) gives the
    general 3 x 3 update to round-off: the same trial stress, equivalent stress and rate."""
    from meshfree.materials import _jaumann_trial_stress

    rng = np.random.default_rng(seed)
    n = 64
    gradient = rng.standard_normal((n, 3, 3)) * 1e4
    gradient[:, 0, 2] = gradient[:, 2, 0] = gradient[:, 1, 2] = gradient[:, 2, 1] = 0.0
    stress = rng.standard_normal((n, 3, 3)) * 1e8
    stress = 0.5 * (stress + np.swapaxes(stress, 1, 2))
    stress[:, 0, 2] = stress[:, 2, 0] = stress[:, 1, 2] = stress[:, 2, 1] = 0.0
    stress -= np.trace(stress, axis1=1, axis2=2)[:, None, None] / 3.0 * np.eye(3)

    def update(gradient):
        out = np.empty((n, 3, 3)), np.empty(n), np.empty(n)
        _jaumann_trial_stress(gradient, stress, 82.9e9, dt, *out)
        return out

    planar = update(gradient)
    general_gradient = gradient.copy()
    general_gradient[:, 0, 2] = 1e-300  # any out-of-plane entry takes the general path
    general = update(general_gradient)
    for fast, slow in zip(planar, general):
        np.testing.assert_allclose(fast, slow, rtol=1e-12, atol=1e-12 * np.abs(slow).max())


@settings(max_examples=50, deadline=None)
@given(strain=st.floats(0.0, 3.0), rate=st.floats(0.0, 1e6), temperature=st.floats(200.0, 1500.0))
def test_compiled_flow_stresses_equal_the_formulas(strain, rate, temperature):
    """The compiled flow stresses the solid step uses are the documented formulas (eq. 3.7
    with its clamps, and the linear law)."""
    inputs = [np.array([value]) for value in (strain, rate, temperature)]
    steel = mf.materials.JohnsonCook.low_strength_4340_steel()
    copper = mf.materials.VonMisesLinearHardening(eos=steel.eos, shear_modulus=46e9, specific_heat=383.0,
                                                  yield_stress=400e6, hardening_modulus=100e6)
    for material in (steel, copper):
        out = np.empty(1)
        material.flow_stress_into(*inputs, out)
        assert out[0] == pytest.approx(float(material.flow_stress(*inputs)[0]), rel=1e-13)


SINGLE_PASS_MATERIALS = {
    "johnson_cook": mf.materials.JohnsonCook.low_strength_4340_steel(),
    "johnson_cook_mie_gruneisen": mf.materials.JohnsonCook.low_strength_4340_steel(eos=mf.eos.MieGruneisen.steel_4340()),
    "linear_hardening": mf.materials.VonMisesLinearHardening(
        eos=mf.eos.LinearBulk(bulk_modulus=169.1e9, reference_density=7830.0), shear_modulus=82.9e9,
        specific_heat=460.0, yield_stress=792e6, hardening_modulus=510e6),
}


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 10_000), dt=st.floats(1e-10, 1e-7), name=st.sampled_from(sorted(SINGLE_PASS_MATERIALS)))
def test_the_single_pass_update_equals_the_general_one(seed, dt, name):
    """A material whose EOS and flow stress give kernels runs in one compiled pass
    (`meshfree.specialise`; the flow stress skipped where the trial stress is below its
    elastic floor); it leaves every field as the general path (`update_strength_general`:
    numpy EOS, trial stress, flow stress and return one after another) does, bit for bit,
    elastic and plastic particles, planar and not."""
    from meshfree.materials import J2Plasticity, Kinematics

    steel = SINGLE_PASS_MATERIALS[name]
    assert mf.materials.compiled_loops(steel) is not None
    rng = np.random.default_rng(seed)
    n = 200
    gradient = rng.standard_normal((n, 3, 3)) * 10.0 ** rng.uniform(2, 6, (n, 1, 1))
    gradient[: n // 2, 0, 2] = gradient[: n // 2, 2, 0] = gradient[: n // 2, 1, 2] = gradient[: n // 2, 2, 1] = 0.0
    states = []
    for _ in range(2):
        state = ParticleState.allocate(set(steel.reads) | set(steel.writes), particle_count=n, dim=2)
        local = np.random.default_rng(seed + 1)
        state.density[...] = 7830.0 * (1.0 + 0.01 * local.standard_normal(n))
        state.plastic_strain[...] = np.where(local.random(n) < 0.5, 0.0, local.uniform(0.0, 1.0, n))
        state.temperature[...] = local.uniform(293.0, 1400.0, n)
        stress = local.standard_normal((n, 3, 3)) * 10.0 ** local.uniform(7, 9.5, (n, 1, 1))
        stress = 0.5 * (stress + np.swapaxes(stress, 1, 2))
        stress[: n // 2, 0, 2] = stress[: n // 2, 2, 0] = stress[: n // 2, 1, 2] = stress[: n // 2, 2, 1] = 0.0
        state.deviatoric_stress[...] = stress - np.trace(stress, axis1=1, axis2=2)[:, None, None] / 3.0 * np.eye(3)
        states.append(state)
    kinematics = Kinematics(velocity_gradient=gradient[:, :2, :2], full_velocity_gradient=gradient,
                            divergence=np.trace(gradient, axis1=1, axis2=2), on_axis=np.zeros(n, dtype=bool))
    before = states[1].plastic_strain.copy()
    steel.update(states[0], kinematics, dt)

    class General(type(steel)):
        update_strength = J2Plasticity.update_strength_general

    general = General(**{attribute.name: getattr(steel, attribute.name) for attribute in steel.__attrs_attrs__})
    general.update(states[1], kinematics, dt)
    yielded = states[1].plastic_strain > before
    assert yielded.any() and not yielded.all()  # both kinds of particle were tried
    np.testing.assert_array_equal(states[0].storage, states[1].storage)


def test_the_built_in_4340_steel_has_the_papers_constants():
    """Batra & Zhang 2008, section 4.2 (low-strength 4340 steel, from their ref. [25]):
    rho = 7830 kg/m^3, mu = 82.9 GPa, K = 169.1 GPa, C = 460 J/(kg K), A = 792 MPa,
    B = 510 MPa, n = 0.26, C = 0.014, m = 1.03, T_M = 1293 K, T_room = 293 K, rate_0 = 1/s.
    Typed here from the paper, not from the code."""
    steel = mf.materials.JohnsonCook.low_strength_4340_steel()
    assert steel.eos.reference_density == 7830.0
    assert steel.shear_modulus == 82.9e9
    assert steel.eos.bulk_modulus == 169.1e9
    assert steel.specific_heat == 460.0
    assert (steel.yield_stress, steel.hardening_modulus, steel.hardening_exponent) == (792e6, 510e6, 0.26)
    assert (steel.strain_rate_coefficient, steel.thermal_exponent) == (0.014, 1.03)
    assert (steel.melt_temperature, steel.room_temperature, steel.reference_strain_rate) == (1293.0, 293.0, 1.0)


#: Johnson-Cook flow stress of the paper's steel (eq. 3.7) at four points, worked out by hand:
#: (plastic strain, rate [1/s], T [K]) -> sigma_Y [MPa], with its three factors.
JOHNSON_COOK_BY_HAND = [
    # (792 + 510 * 0.1**0.26) = 1072.2658; 1 + 0.014 ln 1000 = 1.0967086; T* = 0
    ((0.1, 1e3, 293.0), 1175.9631464),
    # (792 + 510 * 0.5**0.26) = 1217.8948; rate at the reference: 1; 1 - 0.5**1.03 = 0.5102899
    ((0.5, 1.0, 793.0), 621.4793761),
    # A alone = 792; 1 + 0.014 ln 1e5 = 1.1611810; 1 - 0.25**1.03 = 0.7601840
    ((0.0, 1e5, 543.0), 699.1072305),
    # (792 + 510 * 1.2**0.26) = 1326.7580; 1 + 0.014 ln 5e4 = 1.1514769; 1 - 0.75**1.03 = 0.2564450
    ((1.2, 5e4, 1043.0), 391.7790192),
]


@pytest.mark.parametrize("point, expected_mpa", JOHNSON_COOK_BY_HAND)
def test_johnson_cook_flow_stress_equals_values_worked_out_by_hand(point, expected_mpa):
    steel = mf.materials.JohnsonCook.low_strength_4340_steel()
    strain, rate, temperature = (np.array([value]) for value in point)
    assert float(steel.flow_stress(strain, rate, temperature)[0]) / 1e6 == pytest.approx(expected_mpa, rel=1e-9)
    compiled = np.empty(1)
    steel.flow_stress_into(strain, rate, temperature, compiled)
    assert compiled[0] / 1e6 == pytest.approx(expected_mpa, rel=1e-9)


@settings(max_examples=200, deadline=None)
@given(strain=st.floats(0.0, 3.0), rate=st.floats(0.0, 1e7), temperature=st.floats(100.0, 2000.0),
       name=st.sampled_from(sorted(SINGLE_PASS_MATERIALS)))
def test_the_elastic_floor_never_exceeds_the_flow_stress(strain, rate, temperature, name):
    """The single pass skips the flow stress where the trial stress is below the floor; that
    is right only if no state has a flow stress below it."""
    material = SINGLE_PASS_MATERIALS[name]
    parameters = material.flow_stress_parameters
    floor = material.elastic_floor_kernel(temperature, parameters)
    assert floor <= material.flow_stress_kernel(strain, rate, temperature, parameters)
    assert material.flow_stress_kernel(strain, rate, temperature, parameters) == pytest.approx(
        float(material.flow_stress(np.array([strain]), np.array([rate]), np.array([temperature]))[0]), rel=1e-13)


def test_a_material_without_kernels_works_and_is_named_as_slow():
    """A subclass that overrides the numpy flow stress below Johnson-Cook's kernel gets the
    general path (its own law, not the kernel), and `slow_components` names it for the
    summary's warning."""
    from tests.broken_materials import broken

    steel = mf.materials.JohnsonCook.low_strength_4340_steel()
    high = broken("flow_stress", steel)
    assert mf.materials.compiled_loops(high) is None
    assert mf.materials.slow_components(high) == [
        "FlowStressTenPercentHigh (material) has no flow_stress_kernel for its flow_stress"]
    assert mf.materials.slow_components(steel) == []
    out = np.empty(1)
    high.flow_stress_into(np.array([0.1]), np.array([1.0]), np.array([293.0]), out)
    assert out[0] == pytest.approx(1.1 * float(steel.flow_stress(np.array([0.1]), np.array([1.0]),
                                                                   np.array([293.0]))[0]), rel=1e-14)


def test_a_composed_solid_is_the_built_in_material_to_the_bit():
    """`Solid(eos=..., strength=...)` composes any EOS of the density with any flow-stress
    law; with the Johnson-Cook law and the 4340 steel's constants on a Mie-Grueneisen EOS it
    runs a short rod exactly as `JohnsonCook` on that EOS (one kernel, one specialisation),
    and a material file builds it from ``[material.strength]``."""
    from meshfree.material_files import material_from_table, material_table
    from meshfree.problems import taylor

    eos = mf.eos.MieGruneisen.steel_4340()
    steel = mf.materials.JohnsonCook.low_strength_4340_steel(eos=eos)
    law = mf.strength.JohnsonCookFlowStress(
        yield_stress=steel.yield_stress, hardening_modulus=steel.hardening_modulus,
        hardening_exponent=steel.hardening_exponent, strain_rate_coefficient=steel.strain_rate_coefficient,
        thermal_exponent=steel.thermal_exponent, reference_strain_rate=steel.reference_strain_rate,
        room_temperature=steel.room_temperature, melt_temperature=steel.melt_temperature)
    solid = mf.materials.Solid(eos=eos, strength=law, shear_modulus=steel.shear_modulus,
                               specific_heat=steel.specific_heat, room_temperature=steel.room_temperature)
    assert mf.materials.compiled_loops(solid) is mf.materials.compiled_loops(steel)
    assert material_from_table(material_table(solid)) == solid
    states = [taylor.build(material=material, radial_particles=5).run(8e-6, progress=False) for material in (solid, steel)]
    assert states[0].plastic_strain.max() > 0.1
    np.testing.assert_array_equal(states[0].storage, states[1].storage)


# ---------------------------------------------------------------------- LagrangianGas
def _compressed_gas(gamma, rate, steps, duration=0.01, eos=None):
    """A LagrangianGas particle compressed or expanded uniformly over ``duration`` in ``steps``
    updates, as the variational solid moves it: L = diag(rate, 0, 0), and the density of
    F_n+1 = F_n / (1 - dt rate). Its specific energy at the end, and the isentrope's e_0
    (rho / rho_0)^(gamma - 1) at its density."""
    gas = mf.materials.LagrangianGas(eos=eos or mf.eos.IdealGasEOS(gamma=gamma))
    state = ParticleState.allocate({"density", "specific_energy", "pressure", "sound_speed", "deposited_heat", "mass"},
                                   particle_count=1, dim=1)
    state.density[:], state.specific_energy[:], state.mass[:] = 1.2, 2e5, 1.0
    gas.initialise(state)
    dt = duration / steps
    gradient = np.zeros((1, 3, 3))
    gradient[0, 0, 0] = rate
    kinematics = mf.materials.Kinematics(velocity_gradient=gradient[:, :1, :1], full_velocity_gradient=gradient,
                                         divergence=np.full(1, rate), on_axis=np.zeros(1, dtype=bool))
    for _ in range(steps):
        state.density[:] *= 1.0 - dt * rate
        gas.update(state, kinematics, dt)
    return float(state.specific_energy[0]), 2e5 * (float(state.density[0]) / 1.2) ** (gamma - 1.0)


@settings(max_examples=10, deadline=None)
@given(gamma=st.floats(1.1, 3.0), rate=st.floats(-80.0, 80.0).filter(lambda value: abs(value) > 5.0))
def test_a_lagrangian_gas_follows_the_isentrope_to_second_order(gamma, rate):
    """Uniform compression or expansion without dissipation is isentropic: e = e_0 (rho /
    rho_0)^(gamma - 1) along the densities the particle passes through. The energy update's
    error falls as dt^2 (the observed order between 20 and 40 steps, 1.97 at rate -50/s); a
    volume change off the densities' (div U dt (1 - div U dt / 2) / rho_n+1) or the pressure of
    the step's start alone gives order 1 (1.00 and 0.97, measured on a re-implementation of
    the update) and fails."""
    errors = []
    for steps in (20, 40):
        energy, isentrope = _compressed_gas(gamma, rate, steps)
        errors.append(abs(energy - isentrope))
    assert errors[1] > 0.0 and 1.8 < np.log2(errors[0] / errors[1]) < 2.2


def test_a_lagrangian_gas_counts_the_heat_it_is_given_once():
    """Heat deposited into the gas raises its specific energy (and so its pressure) but not its
    ``internal`` term: the energy account counts it in the line of the component that released
    it. Counted twice, the variational solid's account of a gas would gain that heat."""
    gas = mf.materials.LagrangianGas(eos=mf.eos.IdealGasEOS(gamma=1.4))
    state = ParticleState.allocate({"density", "specific_energy", "pressure", "sound_speed", "deposited_heat", "mass"},
                                   particle_count=3, dim=1)
    state.density[:], state.specific_energy[:], state.mass[:] = 1.2, 2e5, 0.5
    before = gas.energy_terms(state)["internal"]
    gas.deposit_heat(state, np.array([10.0, 20.0, 30.0]))
    assert gas.energy_terms(state)["internal"] == pytest.approx(before, rel=1e-14)
    np.testing.assert_allclose(state.specific_energy, [2e5 + 10.0, 2e5 + 20.0, 2e5 + 30.0], rtol=1e-15)


def test_a_lagrangian_gas_refuses_an_eos_of_density_alone():
    """Its pressure would not depend on the energy it advances, and the EOS's stored energy
    would go uncounted: refused, naming the EOS and what it reads."""
    with pytest.raises(ValueError, match="LinearBulk reads \\['density'\\]"):
        mf.materials.LagrangianGas(eos=mf.eos.LinearBulk(bulk_modulus=2e9, reference_density=1000.0))


def test_a_lagrangian_gas_without_a_compiled_eos_takes_the_same_update():
    """An EOS whose numpy pressure overrides its kernel's class has no kernel
    (`meshfree.specialise.kernel_of`): the update runs on numpy, and gives the compiled one's
    energy to round-off (two paths of one update; a difference in either fails)."""

    class NumpyIdealGas(mf.eos.IdealGasEOS):
        def pressure(self, density, specific_energy):
            return (self.gamma - 1.0) * density * specific_energy

    from meshfree.materials import compiled_loops

    slow = mf.materials.LagrangianGas(eos=NumpyIdealGas(gamma=1.4))
    assert compiled_loops(slow) is None
    compiled, _ = _compressed_gas(1.4, -50.0, 40)
    on_numpy, _ = _compressed_gas(1.4, -50.0, 40, eos=NumpyIdealGas(gamma=1.4))
    assert on_numpy == pytest.approx(compiled, rel=1e-13)
