"""Template (`meshfree.specialise`) of the compiled update of a `J2Plasticity` solid.

Its free names are the components' kernels, bound for each combination by
`meshfree.specialise.specialised`:

- ``eos_state(density, specific_energy, parameters) -> (P, K, c)`` (`EOS.state_kernel`);
- ``flow_stress(plastic_strain, strain_rate, temperature, parameters) -> sigma_Y`` and
  ``elastic_floor(temperature, parameters)``, a value sigma_Y is never below at that
  temperature (`J2Plasticity.flow_stress_kernel`, `J2Plasticity.elastic_floor_kernel`).

The tensor algebra (trial stress, radial return, plastic work) is `meshfree.materials`'s,
written once for every material. Nothing here is compiled on import.
"""

import numba
import numpy as np

from meshfree.materials import _in_plane, _in_plane_power_and_energy, _in_plane_trial, _return_of, _trial_stress_of

#: meshfree modules whose compiled functions this template calls (their source is part of
#: the generated module's hash).
DEPENDS_ON = ("meshfree.materials",)
CACHE = False  # the generated module sets it


@numba.njit(cache=CACHE, parallel=True)
def eos_state_loop(density, specific_energy, eos_parameters, shear_modulus, pressure, sound_speed):
    """P from the EOS (eq. 3.17 for `LinearBulk`) and the longitudinal wave speed
    sqrt((K + 4 mu / 3) / rho) per particle; ``specific_energy`` may be empty (a solid that
    carries none: the kernel is given 0)."""
    carried = specific_energy.size == density.size
    for p in numba.prange(density.size):
        energy = specific_energy[p] if carried else 0.0
        value, modulus, _ = eos_state(density[p], energy, eos_parameters)  # noqa: F821 (bound by specialise)
        pressure[p] = value
        sound_speed[p] = np.sqrt((modulus + 4.0 / 3.0 * shear_modulus) / density[p])


@numba.njit(cache=CACHE, parallel=True)
def gas_state_loop(density, specific_energy, eos_parameters, pressure, sound_speed):
    """P and the adiabatic sound speed of the EOS per particle (a material without strength)."""
    for p in numba.prange(density.size):
        value, _, speed = eos_state(density[p], specific_energy[p], eos_parameters)  # noqa: F821
        pressure[p] = value
        sound_speed[p] = speed


@numba.njit(cache=CACHE, parallel=True)
def gas_energy_loop(density, velocity_gradient, dt, specific_energy, eos_parameters, pressure, sound_speed):
    """The energy balance de = -P dv over the step (`meshfree.materials.LagrangianGas`): dv
    the change of the specific volume, from the physical velocity gradient L (n, 3, 3), and P
    the mean of the step's two ends (the trapezoidal rule), solved per particle by fixed-point
    iteration on the end pressure (a contraction of factor about (gamma - 1) div U dt / 2);
    then P and the sound speed at the step's end. ``pressure`` holds the start's on entry."""
    for p in numba.prange(density.size):
        rho = density[p]
        start_energy = specific_energy[p]
        start_pressure = pressure[p]
        # dv = (1 - det(I - dt L)) / rho_n+1: with L = Fdot F_n+1^-1, F_n = (I - dt L) F_n+1,
        # so this is the change of the specific volume the formulation's density makes.
        a = 1.0 - dt * velocity_gradient[p, 0, 0]
        b = -dt * velocity_gradient[p, 0, 1]
        c = -dt * velocity_gradient[p, 0, 2]
        d = -dt * velocity_gradient[p, 1, 0]
        e = 1.0 - dt * velocity_gradient[p, 1, 1]
        f = -dt * velocity_gradient[p, 1, 2]
        g = -dt * velocity_gradient[p, 2, 0]
        h = -dt * velocity_gradient[p, 2, 1]
        k = 1.0 - dt * velocity_gradient[p, 2, 2]
        volume_change = (1.0 - (a * (e * k - f * h) - b * (d * k - f * g) + c * (d * h - e * g))) / rho
        end_pressure = start_pressure
        energy = start_energy
        speed = 0.0
        for _ in range(GAS_ENERGY_ITERATIONS):
            energy = start_energy - 0.5 * (start_pressure + end_pressure) * volume_change
            value, _, speed = eos_state(rho, energy, eos_parameters)  # noqa: F821
            converged = abs(value - end_pressure) <= 1e-15 * abs(value)
            end_pressure = value
            if converged:
                break
        specific_energy[p] = energy
        pressure[p] = end_pressure
        sound_speed[p] = speed


#: Iterations of `gas_energy_loop` at most (each multiplies the error by about
#: (gamma - 1) div U dt / 2, below 0.1 at any Courant number the time step allows).
GAS_ENERGY_ITERATIONS = 20


@numba.njit(cache=CACHE, parallel=True)
def flow_stress_loop(plastic_strain, strain_rate, temperature, flow_parameters, out):
    """sigma_Y per particle."""
    for p in numba.prange(out.size):
        out[p] = flow_stress(plastic_strain[p], strain_rate[p], temperature[p], flow_parameters)  # noqa: F821


@numba.njit(cache=CACHE)
def _yield_stress(equivalent, plastic_strain, rate, temperature, flow_parameters):
    """sigma_Y at the start of the step, or the elastic floor where the trial stress is below
    it: that particle is elastic whatever sigma_Y is, and the return does not use sigma_Y
    then (most particles of a run are elastic, so the law's powers and logarithms are saved)."""
    floor = elastic_floor(temperature, flow_parameters)  # noqa: F821
    if equivalent <= floor:
        return floor
    return flow_stress(plastic_strain, rate, temperature, flow_parameters)  # noqa: F821


@numba.njit(cache=CACHE, inline="always")
def _in_plane_update(p, gradient, density, shear_modulus, dt, flow_parameters, heating, stress, plastic_strain,
                     plastic_work, temperature):
    """The trial stress, sigma_Y and `_return_of` of one in-plane particle on its five non-zero
    components held in registers. Every operation is that of the general path, in the same
    order (the terms it leaves out are exact zeros), so the result is the same to the bit."""
    L00, L01, L10, L11, L22 = gradient[p, 0, 0], gradient[p, 0, 1], gradient[p, 1, 0], gradient[p, 1, 1], gradient[p, 2, 2]
    s00, s01, s10, s11, s22 = stress[p, 0, 0], stress[p, 0, 1], stress[p, 1, 0], stress[p, 1, 1], stress[p, 2, 2]
    t00, t01, t10, t11, t22, equivalent, rate = _in_plane_trial(L00, L01, L10, L11, L22, s00, s01, s10, s11, s22,
                                                                shear_modulus, dt)
    yield_stress = _yield_stress(equivalent, plastic_strain[p], rate, temperature[p], flow_parameters)
    plastic = equivalent > yield_stress
    ratio = yield_stress / equivalent if plastic else 1.0
    v00, v01, v10, v11, v22 = ratio * t00, ratio * t01, ratio * t10, ratio * t11, ratio * t22
    for i in range(3):
        for j in range(3):
            stress[p, i, j] = 0.0
    stress[p, 0, 0], stress[p, 0, 1], stress[p, 1, 0], stress[p, 1, 1], stress[p, 2, 2] = v00, v01, v10, v11, v22
    if plastic:  # the stress powers are needed for the plastic work only
        power_before, energy_before = _in_plane_power_and_energy(s00, s01, s10, s11, s22, L00, L01, L10, L11, L22)
        power_after, energy_after = _in_plane_power_and_energy(v00, v01, v10, v11, v22, L00, L01, L10, L11, L22)
        plastic_strain[p] += (equivalent - yield_stress) / (3.0 * shear_modulus)
        work = (0.5 * (power_before + power_after) * dt
                - (energy_after - energy_before) / (4.0 * shear_modulus)) / density[p]
        plastic_work[p] += work
        temperature[p] += heating * work


@numba.njit(cache=CACHE, parallel=True)
def strength_update(gradient, density, eos_parameters, shear_modulus, dt, flow_parameters, heating, trial,
                    equivalent, rate, pressure, sound_speed, stress, plastic_strain, plastic_work, temperature):
    """The whole `J2Plasticity.update_strength`, one pass per particle: P and the wave speed
    from the EOS, the trial stress (eqs. 3.9-3.11), sigma_Y at the start of the step and the
    radial return with its plastic work and heating (eqs. 3.12-3.21, 3.5-3.6)."""
    for p in numba.prange(density.size):
        value, modulus, _ = eos_state(density[p], 0.0, eos_parameters)  # noqa: F821
        pressure[p] = value
        sound_speed[p] = np.sqrt((modulus + 4.0 / 3.0 * shear_modulus) / density[p])
        if _in_plane(p, gradient, stress):
            _in_plane_update(p, gradient, density, shear_modulus, dt, flow_parameters, heating, stress, plastic_strain,
                             plastic_work, temperature)
            continue
        _trial_stress_of(p, gradient, stress, shear_modulus, dt, trial, equivalent, rate)
        yield_stress = _yield_stress(equivalent[p], plastic_strain[p], rate[p], temperature[p], flow_parameters)
        _return_of(p, gradient, trial, equivalent, yield_stress, density, shear_modulus, dt, heating, stress,
                   plastic_strain, plastic_work, temperature)
