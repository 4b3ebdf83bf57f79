"""Time integrators.

An `Integrator` advances the state by one step through the system interface of the
formulation's workspace (`meshfree.formulations.base`), numbered as called by the
central-difference scheme:

1. ``constrain_velocity(state, kick)``: the boundaries' essential velocity conditions after
   the kick of length ``kick``;
2. ``prepare(state, dt)``: kinematics at the current positions, which the drift moved by
   ``dt`` times the velocity;
3. ``first_order_rates(state)``: rates of the fields integrated to first order (density,
   specific energy), from the current velocity;
4. ``update_material(state, dt)``: the constitutive update at the end of the step;
5. ``acceleration(state, out)``: dU/dt at the end of the step.
"""

from __future__ import annotations

import abc

import numba
import numpy as np
from attrs import frozen

__all__ = ["Integrator", "CentralDifference", "kinetic_energy"]


@frozen(kw_only=True)
class Integrator(abc.ABC):
    """Advance a state in place. Subclasses implement ``_advance``. An integrator is a value
    object: what it must remember between steps (the last step's length) is part of the
    state (``ParticleState.last_dt``), so that the last good state and a checkpoint carry it
    and one integrator can drive any number of simulations."""

    @property
    def name(self) -> str:
        return type(self).__name__

    def step(self, state, system, dt: float) -> None:
        if not dt > 0.0:
            raise ValueError(f"dt must be positive, got {dt!r}")
        self._advance(state, system, dt)
        state.time += dt
        state.step += 1
        state.last_dt = dt

    def memory(self, state) -> dict:
        """The integrator's memory between steps, for a checkpoint."""
        return {"last_dt": state.last_dt}

    def restore_memory(self, state, memory) -> None:
        state.last_dt = None if memory["last_dt"] is None else float(memory["last_dt"])

    def synchronised_velocity(self, state):
        """The velocity at the same time as the positions (for output and energy accounts)."""
        return state.velocity

    def kinetic_energy(self, state) -> float:
        """Kinetic energy [J] of the synchronised velocity."""
        return kinetic_energy(state)

    @abc.abstractmethod
    def _advance(self, state, system, dt: float) -> None: ...


@frozen(kw_only=True)
class CentralDifference(Integrator):
    """The central-difference (leapfrog) method with which the paper integrates eqs. 3.1-3.4
    in time (Batra & Zhang 2008, section 3).

    Velocities at half steps, everything else at whole steps::

        U^{n+1/2} = U^{n-1/2} + (dt^{n-1/2} + dt^{n+1/2}) / 2 a^n   (dt^{-1/2} = 0 at start)
        x^{n+1}   = x^n + dt^{n+1/2} U^{n+1/2}
        rho^{n+1} = rho^n exp(-dt^{n+1/2} div U^{n+1/2})   (exact for the continuity equation
                    with div U held over the step; keeps rho > 0)
        e^{n+1}   = e^n + dt^{n+1/2} de/dt(U^{n+1/2}, x^{n+1})
        then the material update and a^{n+1} at x^{n+1}.
    """

    def _advance(self, state, system, dt):
        kick = 0.5 * dt if state.last_dt is None else 0.5 * (state.last_dt + dt)
        _add_scaled(state.velocity, state.acceleration, kick)
        system.constrain_velocity(state, kick)
        _add_scaled(state.position, state.velocity, dt)
        system.prepare(state, dt)
        for name, rate in system.first_order_rates(state).items():
            if name == "density":
                # rho' = -rho div U integrated exactly over the step for the midpoint div U:
                # the same order as the explicit update, and the density stays positive.
                state.density[...] *= np.exp(dt * rate / state.density)
            else:
                state.arrays[name][...] += dt * rate
        system.update_material(state, dt)
        system.acceleration(state, state.acceleration)

    def synchronised_velocity(self, state):
        # U^{n+1} = U^{n+1/2} + dt/2 a^{n+1}
        if state.last_dt is None:
            return state.velocity
        return state.velocity + 0.5 * state.last_dt * state.acceleration

    def kinetic_energy(self, state) -> float:
        return kinetic_energy(state, 0.0 if state.last_dt is None else 0.5 * state.last_dt)


def kinetic_energy(state, half_step: float = 0.0) -> float:
    """``sum 1/2 m |U + half_step a|^2`` [J] (half_step = 0: of the stored velocities)."""
    acceleration = state.acceleration if half_step else state.velocity
    return _kinetic_energy(state.mass, state.velocity, acceleration, half_step)


@numba.njit(cache=True, parallel=True)
def _add_scaled(target, values, factor):
    """target += factor * values, for (n, d) arrays."""
    for i in numba.prange(target.shape[0]):
        for a in range(target.shape[1]):
            target[i, a] += factor * values[i, a]


@numba.njit(cache=True)
def _kinetic_energy(mass, velocity, acceleration, half_step):
    """sum 1/2 m |U + half_step a|^2."""
    total = 0.0
    for i in range(mass.size):
        speed2 = 0.0
        for a in range(velocity.shape[1]):
            u = velocity[i, a] + half_step * acceleration[i, a]
            speed2 += u * u
        total += 0.5 * mass[i] * speed2
    return total
