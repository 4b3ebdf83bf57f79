"""Materials: the constitutive response of a body.

A `Material` owns an `EOS` and updates, after the balance laws have advanced density (and
energy where it is carried), the fields it writes: at least ``pressure`` and
``sound_speed``. Solids add a deviatoric stress and internal variables. A user adds a
material by subclassing `Material` (see ``docs/add-a-material.md``); a plugin registers it
in the ``meshfree.materials`` entry-point group.

Examples
--------
>>> import meshfree as mf
>>> gas = mf.materials.IdealGas(eos=mf.eos.IdealGasEOS(gamma=5 / 3))
>>> sorted(gas.reads), sorted(gas.writes)
(['density', 'specific_energy'], ['pressure', 'sound_speed'])
"""

from __future__ import annotations

import abc

import numba
import numpy as np
from attrs import field, frozen, validators

from .eos import EOS, IdealGasEOS, LinearBulk
from .failure import FAILED, Failure, fail
from .particles import ParticleState
from .specialise import defined_by, kernel_of, specialised
from .strength import FlowStress, JohnsonCookFlowStress, LinearHardeningFlowStress, flow_stress_johnson_cook

__all__ = ["Material", "Kinematics", "IdealGas", "LagrangianGas", "J2Plasticity", "JohnsonCook", "VonMisesLinearHardening",
           "Solid", "flow_stress_johnson_cook", "scratch_array", "compiled_loops", "slow_components"]

_STRENGTH_TEMPLATE = "meshfree._strength_loops"


def compiled_loops(material) -> object | None:
    """The module of compiled loops specialised for ``material``'s kernels
    (`meshfree.specialise`; cached), or None where a component has no kernel."""
    eos_kernel = kernel_of(type(material.eos), "state_kernel", "pressure")
    if eos_kernel is None:
        return None
    kernels = [("eos_state", eos_kernel)]
    if isinstance(material, J2Plasticity):
        flow, floor = material.flow_kernels()
        if flow is None or defined_by(type(material), "return_map") is not J2Plasticity:
            return None
        kernels += [("flow_stress", flow), ("elastic_floor", floor or _no_elastic_floor)]
    else:
        kernels += [("flow_stress", _no_flow_stress), ("elastic_floor", _no_elastic_floor)]
    return specialised(_STRENGTH_TEMPLATE, tuple(kernels))


def slow_components(material) -> list[str]:
    """The components of ``material`` that run on numpy methods instead of compiled kernels,
    each with what it lacks (for the warning of a run's summary)."""
    slow = []
    if kernel_of(type(material.eos), "state_kernel", "pressure") is None:
        slow.append(f"{type(material.eos).__name__} (EOS) has no state_kernel")
    if isinstance(material, J2Plasticity):
        if material.flow_kernels()[0] is None:
            if isinstance(material, Solid):
                slow.append(f"{material.strength.name} (flow stress) has no kernel for its flow_stress")
            else:
                slow.append(f"{material.name} (material) has no flow_stress_kernel for its flow_stress")
        elif defined_by(type(material), "return_map") is not J2Plasticity:
            slow.append(f"{material.name} (material) overrides return_map")
    return slow


def _no_elastic_floor(temperature, parameters):
    """The elastic floor of a flow stress that gives none: 0 (every trial stress is
    evaluated)."""
    return 0.0


def _no_flow_stress(plastic_strain, strain_rate, temperature, parameters):
    """The flow stress of a material without strength (never called)."""
    return 0.0


@frozen(kw_only=True)
class Kinematics:
    """What the balance laws computed this step and hand to the material: the velocity
    gradient ``L[i, a, b] = dU_a/dx_b`` in the computational coordinates, the (n, 3, 3)
    physical one (`Geometry.full_velocity_gradient`) and the divergence of U with its
    curvature terms. ``scratch`` keeps a material's work arrays between steps where the
    formulation hands the same `Kinematics` to every step (`scratch_array`)."""

    velocity_gradient: object
    full_velocity_gradient: object
    divergence: object
    on_axis: object
    scratch: dict = field(factory=dict, eq=False, repr=False)


def scratch_array(kinematics: Kinematics | None, name: str, shape: tuple[int, ...]) -> np.ndarray:
    """A work array of ``shape`` kept in ``kinematics.scratch`` under ``name`` (allocated
    once, then reused: its content is not kept from one call to the next)."""
    if kinematics is None:
        return np.empty(shape)
    array = kinematics.scratch.get(name)
    if array is None or array.shape != shape:
        array = kinematics.scratch[name] = np.empty(shape)
    return array


@frozen(kw_only=True)
class Material(abc.ABC):
    """Constitutive model of a body.

    1. ``eos`` gives the pressure and the sound speed.
    2. ``reads`` and ``writes`` name the particle fields it uses; the defaults are the EOS's
       inputs and ``pressure, sound_speed``, computed afresh each step. ``evolves`` names
       internal variables advanced in time (default none), which need initial values
       (new fields are registered with `meshfree.particles.register_field`).
    3. ``update(state, kinematics, dt)`` sets the written fields at the end of a step.
    4. ``initialise(state)`` sets them at time 0 (by default: ``update`` with dt = 0).
    5. ``internal_fields``: the internal variables with their initial values (a scene takes
       them from here and assumes nothing about the model).
    6. ``energy_terms(state)``: the energy the material holds, by name [J] (stored elastic
       energy, plastic work, ...), for the energy account of a run.
    7. ``deposit_heat(state, specific_heat)``: take up heat [J/kg per particle] released by
       numerical dissipation (default: into ``specific_energy`` when the scene carries it).
    """

    eos: EOS = field(validator=validators.instance_of(EOS))

    @property
    def name(self) -> str:
        return type(self).__name__

    @property
    def reads(self) -> frozenset[str]:
        return self.eos.reads

    @property
    def writes(self) -> frozenset[str]:
        return frozenset({"pressure", "sound_speed"})

    @property
    def evolves(self) -> frozenset[str]:
        return frozenset()

    def initialise(self, state: ParticleState) -> None:
        self.update(state, None, 0.0)

    @property
    def internal_fields(self) -> dict[str, float]:
        """Internal variables and their initial values (default: none)."""
        return {}

    def energy_terms(self, state: ParticleState) -> dict[str, float]:
        """Energy held by the material [J], by name: the internal energy where the scene
        carries it (default)."""
        if "specific_energy" in state:
            return {"internal": float((state.mass * state.specific_energy).sum())}
        return {}

    def deposit_heat(self, state: ParticleState, specific_heat: np.ndarray) -> None:
        """Heat released by numerical dissipation, per unit mass [J/kg]."""
        if "specific_energy" in state:
            state.specific_energy[...] += specific_heat

    @abc.abstractmethod
    def update(self, state: ParticleState, kinematics: Kinematics | None, dt: float) -> None:
        """Set every field in ``writes`` from the current state."""


def _energy(state, eos):
    return state.specific_energy if "specific_energy" in eos.reads else None


@frozen(kw_only=True)
class IdealGas(Material):
    """An inviscid ideal gas: pressure and sound speed from its EOS, no deviatoric stress
    (Batra & Zhang 2008, eqs. 4.1-4.4)."""

    eos: EOS = field(factory=lambda: IdealGasEOS(gamma=5.0 / 3.0), validator=validators.instance_of(EOS))

    def update(self, state, kinematics, dt):
        loops = compiled_loops(self)
        if loops is not None and "specific_energy" in state:
            loops.gas_state_loop(state.density, state.specific_energy, self.eos.kernel_parameters, state.pressure,
                                 state.sound_speed)
            return
        energy = _energy(state, self.eos)
        state.pressure[...] = self.eos.pressure(state.density, energy)
        state.sound_speed[...] = self.eos.sound_speed(state.density, energy)


#: The fixed point's iterations at most (`meshfree._strength_loops.GAS_ENERGY_ITERATIONS`).
_GAS_ENERGY_ITERATIONS = 20


def _energy_dependent_eos(instance, attribute, value):
    if "specific_energy" not in value.reads:
        raise ValueError(f"LagrangianGas advances the specific energy that its EOS's pressure depends on; "
                         f"{type(value).__name__} reads {sorted(value.reads)} (its energy of compression would not be "
                         f"counted): give an EOS of density and specific energy, e.g. ideal_gas_eos")


@frozen(kw_only=True)
class LagrangianGas(Material):
    """An inviscid gas for a formulation that leaves the energy balance to its material (the
    variational solid, `meshfree.formulations.VariationalSolid`, which advances positions and
    velocities only): a gas body beside solid bodies, or alone. It carries no deviatoric stress
    (the formulation takes none where the state has none) and advances its own specific energy
    by the energy balance of an inviscid gas (Batra & Zhang 2008, eq. 4.3 without the
    viscous term),

        e_n+1 = e_n - (P_n + P_n+1) / 2  dv,    dv = (1 - det(I - dt L)) / rho_n+1,

    the trapezoidal rule in the pressure (the internal forces of the central-difference scheme
    act with the stress of both ends of a step, `J2Plasticity`, step 4) over the change of the
    specific volume. The variational solid's velocity gradient is L = Fdot F_n+1^-1 with
    F_n+1 = F_n + dt Fdot, so F_n = (I - dt L) F_n+1 and the density it gives, rho_0 / det F,
    changes the specific volume by exactly this dv (to first order in dt, div U dt / rho_n+1).
    Then the pressure's work on the gas is the work of the step's internal forces on it, the
    mean of its two ends' stresses over the change of volume. ``P_n+1`` depends on
    ``e_n+1`` through the EOS, so the update is solved by fixed-point iteration
    (`meshfree._strength_loops.gas_energy_loop`; for the ideal gas its exact solution is
    ``e_n+1 = (e_n - P_n dv / 2) / (1 + (gamma - 1) rho_n+1 dv / 2)``). On a uniform compression
    it follows the isentrope e ~ rho^(gamma - 1) of the densities it is given to second order
    (measured, tests/test_materials.py). The formulation's viscous and hourglass heat goes into
    ``specific_energy`` (`deposit_heat`). ``L`` and ``rho`` are those of the formulation's
    kinematics at the step's end.

    The heat raises the pressure, so it stays in ``e``, but the energy account counts it in
    the line of the component that released it (``hourglass_heat``, ``viscous_heat``, an
    anvil's friction heat); ``deposited_heat`` keeps what ``e`` holds of it, and the
    material's ``internal`` term is the rest, ``sum m (e - deposited_heat)``, so that no heat
    is counted twice.

    Under a formulation that advances ``specific_energy`` itself (`TotalLagrangian`) the
    energy would be advanced twice; a `Simulation` refuses that (a field evolved by two
    components). There `IdealGas` is the gas."""

    eos: EOS = field(factory=lambda: IdealGasEOS(gamma=5.0 / 3.0),
                     validator=[validators.instance_of(EOS), _energy_dependent_eos])

    @property
    def reads(self):
        return frozenset({"density", "specific_energy", "pressure", *self.eos.reads})

    @property
    def evolves(self):
        return frozenset({"specific_energy", "deposited_heat"})

    @property
    def internal_fields(self) -> dict[str, float]:
        return {"specific_energy": 0.0, "deposited_heat": 0.0}

    def deposit_heat(self, state, specific_heat):
        state.specific_energy[...] += specific_heat
        state.deposited_heat[...] += specific_heat

    def energy_terms(self, state):
        return {"internal": float(np.dot(state.mass, state.specific_energy) - np.dot(state.mass, state.deposited_heat))}

    def initialise(self, state):
        energy = _energy(state, self.eos)
        state.pressure[...] = self.eos.pressure(state.density, energy)
        state.sound_speed[...] = self.eos.sound_speed(state.density, energy)

    def update(self, state, kinematics, dt):
        if kinematics is None or dt == 0.0:
            self.initialise(state)
            return
        loops = compiled_loops(self)
        if loops is not None:
            loops.gas_energy_loop(state.density, kinematics.full_velocity_gradient, float(dt), state.specific_energy,
                                  self.eos.kernel_parameters, state.pressure, state.sound_speed)
            return
        # Without a kernel: the same fixed point on numpy arrays (its work arrays kept in the
        # kinematics' scratch).
        shape = state.density.shape
        start_energy, start_pressure, volume_change = (scratch_array(kinematics, f"lagrangian_gas_{name}", shape)
                                                       for name in ("energy", "pressure", "volume_change"))
        start_energy[...] = state.specific_energy
        start_pressure[...] = state.pressure
        gradient = np.asarray(kinematics.full_velocity_gradient)
        volume_change[...] = (1.0 - np.linalg.det(np.eye(3) - dt * gradient)) / state.density
        for _ in range(_GAS_ENERGY_ITERATIONS):
            state.specific_energy[...] = start_energy - 0.5 * (start_pressure + state.pressure) * volume_change
            end_pressure = self.eos.pressure(state.density, state.specific_energy)
            converged = np.all(np.abs(end_pressure - state.pressure) <= 1e-15 * np.abs(end_pressure))
            state.pressure[...] = end_pressure
            if converged:
                break
        state.sound_speed[...] = self.eos.sound_speed(state.density, state.specific_energy)


#: The specific energy a solid does not carry (`eos_state_loop` gives its kernel 0).
_NO_ENERGY = np.empty(0)


def _solid_eos(instance, attribute, value):
    if value.reads != frozenset({"density"}):
        raise ValueError(f"a J2Plasticity solid carries no internal energy, so its EOS must read density alone; "
                         f"{type(value).__name__} reads {sorted(value.reads)}")
    if type(value).energy_potential is EOS.energy_potential:
        raise ValueError(f"{type(value).__name__} gives no energy_potential(density): a solid's energy account "
                         f"needs the energy its EOS stores")


def _above_room_temperature(instance, attribute, value):
    if not value > instance.room_temperature:
        raise ValueError(
            f"melt_temperature={value} K must exceed room_temperature={instance.room_temperature} K"
        )


@frozen(kw_only=True)
class J2Plasticity(Material):
    """An elastic-plastic solid with a von Mises yield surface and isotropic hardening,
    adiabatic heating and any EOS of the density alone (Batra & Zhang 2008, eqs. 3.5-3.21,
    whose EOS is `LinearBulk`). Subclasses give the flow stress twice:

    - ``flow_stress(plastic_strain, strain_rate, temperature)`` on arrays (numpy);
    - ``flow_stress_kernel(plastic_strain, strain_rate, temperature, parameters)``, the same
      law as a plain scalar ``@staticmethod`` that meshfree compiles into its return map
      (`meshfree.specialise`), with ``flow_stress_parameters``, the floats it reads, and
      optionally ``elastic_floor_kernel(temperature, parameters)``, a value the flow stress
      is never below at that temperature (a trial stress under it is elastic, and the law is
      not evaluated). A material without the kernel still works, on numpy, more slowly, and
      the summary of a run names it (`slow_components`).

    Each step, with D and W the symmetric and skew parts of the physical velocity gradient:

    1. Trial deviatoric stress from the Jaumann rate (eqs. 3.9-3.11), integrated with the
       Hughes-Winget rotation Q = (I - dt W/2)^-1 (I + dt W/2), which agrees with the
       explicit Jaumann update to first order and is exact for a rigid rotation (objective):
       ``S* = Q S Q^T + 2 mu dev(D) dt``.
    2. Radial return onto the von Mises surface (eqs. 3.12-3.16):
       ``S_eq = sqrt(3/2 S*:S*)``, ``f = min(sigma_Y / S_eq, 1)``, ``S = f S*``.
    3. Effective plastic strain increment (eqs. 3.20-3.21): ``(1 - f) S_eq / (3 mu)``.
    4. Plastic work per unit volume, in a plastic step: the deviatoric stress power over the
       step, by the trapezoidal rule ``(S_n + S_n+1):D dt / 2``, less the change of the stored
       elastic energy ``S:S / (4 mu)``; in an elastic step, none. This is the plastic
       dissipation ``S:D^p`` of the continuum (e.g. Simo & Hughes, Computational Inelasticity,
       1998, section 1.2), discretised so that the material takes up exactly the work that the
       central-difference integrator makes the internal forces do (their stress is the
       average of the step's two ends). Adiabatic heating (eqs. 3.5-3.6): a fraction beta
       (Taylor-Quinney, 1 in the paper) of it raises ``T`` by ``w / C``.
    5. Pressure from the EOS (eq. 3.17 for `LinearBulk`), sound speed sqrt((K + 4 mu / 3) / rho)
       with K the EOS's tangent bulk modulus; the stored elastic energy is ``S:S / (4 mu)``
       per unit volume and the EOS's `EOS.energy_potential` per unit mass.

    Beside it, ``flow_work`` accumulates the plastic work of eq. 3.5 from what the material
    reports: ``sqrt(3/2 S:S) d eps_p / rho`` per unit mass, with the stress and the plastic
    strain increment of the step's end (after the failure pass, where there is one). Where the
    return map and its reported plastic strain agree, the two differ by the rectangle rule's
    first-order error in dt, so their gap falls with dt (`plastic_work_accounts`); a
    material whose reported plastic strain or stress is off its return map opens a gap that
    does not. The energy account books ``plastic_work``, and closes for any material that
    books its own remainder: it checks the forces and the time integration, not the material.

    The effective strain rate is ``sqrt(2/3 dev(D):dev(D))``, the rate work-conjugate to
    sigma_Y. sigma_Y is evaluated at the start of the step (explicit return).
    """

    eos: EOS = field(validator=[validators.instance_of(EOS), _solid_eos])
    shear_modulus: float = field(converter=float, validator=validators.gt(0.0))  # mu [Pa]
    specific_heat: float = field(converter=float, validator=validators.gt(0.0))  # C [J/(kg K)]
    room_temperature: float = field(default=293.0, converter=float, validator=validators.gt(0.0))  # T_room [K]
    taylor_quinney: float = field(default=1.0, converter=float, validator=[validators.ge(0.0), validators.le(1.0)])
    #: When a particle fails (`meshfree.failure`); None: never (no damage field).
    failure: Failure | None = field(default=None, validator=validators.optional(validators.instance_of(Failure)))

    #: ``(plastic_strain, strain_rate, temperature, parameters) -> sigma_Y``; None: numpy only.
    flow_stress_kernel = None
    #: ``(temperature, parameters) ->`` a lower bound of sigma_Y; None: 0.
    elastic_floor_kernel = None

    def __attrs_post_init__(self):
        if self.failure is not None and not isinstance(self.eos, LinearBulk):
            raise ValueError(f"failure={type(self.failure).__name__} releases the stored energy of a LinearBulk EOS; "
                             f"{type(self.eos).__name__} is not one")

    @property
    def flow_stress_parameters(self) -> tuple[float, ...]:
        """The floats `flow_stress_kernel` reads, in its order."""
        return ()

    def flow_kernels(self):
        """(flow stress kernel, elastic floor kernel or None) of this material, or (None, None)
        where its numpy ``flow_stress`` is its law (`meshfree.specialise.kernel_of`)."""
        kernel = kernel_of(type(self), "flow_stress_kernel", "flow_stress")
        return kernel, (getattr(type(self), "elastic_floor_kernel", None) if kernel is not None else None)

    @property
    def reads(self):
        return frozenset({"density", *self.evolves})

    @property
    def evolves(self):
        """Internal variables advanced in time: they need initial values."""
        return frozenset(self.internal_fields)

    @property
    def internal_fields(self) -> dict[str, float]:
        fields = {"deviatoric_stress": 0.0, "plastic_strain": 0.0, "temperature": self.room_temperature,
                  "plastic_work": 0.0, "flow_work": 0.0}
        if self.failure is not None:
            fields.update({"damage": 0.0, "failure_energy": 0.0})
        return fields

    @abc.abstractmethod
    def flow_stress(self, plastic_strain, strain_rate, temperature) -> np.ndarray:
        """sigma_Y [Pa]."""

    def flow_stress_into(self, plastic_strain, strain_rate, temperature, out) -> None:
        """sigma_Y into ``out``: the compiled kernel where the material has one, else
        `flow_stress`."""
        loops = compiled_loops(self)
        if loops is None:
            out[...] = self.flow_stress(plastic_strain, strain_rate, temperature)
            return
        loops.flow_stress_loop(plastic_strain, strain_rate, temperature, self.flow_stress_parameters, out)

    def wave_speed(self, density) -> np.ndarray:
        return np.sqrt((self.eos.tangent_bulk_modulus(density) + 4.0 / 3.0 * self.shear_modulus) / density)

    def update(self, state, kinematics, dt):
        """`update_strength`, then the failure pass where the material has a `failure`
        (`meshfree.failure`): accumulated damage, and for the failed particles no deviatoric
        stress, no tension and no plastic work; then the step's ``flow_work`` (class
        docstring)."""
        if kinematics is None or dt == 0.0:
            self.update_strength(state, kinematics, dt)
            if self.failure is not None:
                _no_tension_where_failed(state.pressure, state.damage)
            return
        if self.failure is None:
            strain_before = scratch_array(kinematics, "plastic_strain_before", state.plastic_strain.shape)
            strain_before[...] = state.plastic_strain
            self.update_strength(state, kinematics, dt)
            _add_flow_work(state.deviatoric_stress, state.plastic_strain, strain_before, state.density, state.flow_work)
            return
        before = {name: scratch_array(kinematics, f"{name}_before", state.arrays[name].shape)
                  for name in ("deviatoric_stress", "plastic_strain", "plastic_work", "temperature")}
        for name, array in before.items():
            array[...] = state.arrays[name]
        self.update_strength(state, kinematics, dt)
        code, parameters = self.failure.criterion(self)
        fail(code, np.array(parameters), np.ascontiguousarray(kinematics.full_velocity_gradient, dtype=np.float64),
             state.density, self.eos.reference_density, self.eos.bulk_modulus, self.shear_modulus, float(dt),
             state.pressure, state.deviatoric_stress, state.plastic_strain, state.plastic_work, state.temperature,
             state.damage, state.failure_energy, before["deviatoric_stress"], before["plastic_strain"],
             before["plastic_work"], before["temperature"])
        _add_flow_work(state.deviatoric_stress, state.plastic_strain, before["plastic_strain"], state.density,
                       state.flow_work)

    def plastic_work_accounts(self, state) -> dict:
        """The plastic work of the body two ways [J] (class docstring): ``remainder`` (the
        stress power less the stored elastic energy, booked by the energy account) and
        ``flow_stress`` (sum m integral of sigma_Y d eps_p / rho), and their ``gap``."""
        remainder = float(np.dot(state.mass, state.plastic_work))
        flow = float(np.dot(state.mass, state.flow_work))
        return {"remainder": remainder, "flow_stress": flow, "gap": remainder - flow}

    def update_strength(self, state, kinematics, dt):
        """Pressure, wave speed and the return map of the class docstring: one compiled pass
        per particle where the EOS and the flow stress give kernels (`compiled_loops`), numpy
        and the general loops otherwise."""
        loops = compiled_loops(self)
        moving = kinematics is not None and dt != 0.0
        if loops is not None and moving:
            gradient = np.ascontiguousarray(kinematics.full_velocity_gradient, dtype=np.float64)
            n = gradient.shape[0]
            loops.strength_update(
                gradient, state.density, self.eos.kernel_parameters, self.shear_modulus, float(dt),
                self.flow_stress_parameters, self.taylor_quinney / self.specific_heat,
                scratch_array(kinematics, "trial_stress", (n, 3, 3)),
                scratch_array(kinematics, "trial_equivalent_stress", (n,)),
                scratch_array(kinematics, "effective_strain_rate", (n,)), state.pressure, state.sound_speed,
                state.deviatoric_stress, state.plastic_strain, state.plastic_work, state.temperature)
            return
        if loops is not None:
            loops.eos_state_loop(state.density, _NO_ENERGY, self.eos.kernel_parameters, self.shear_modulus,
                                 state.pressure, state.sound_speed)
            return
        self.update_strength_general(state, kinematics, dt)

    def update_strength_general(self, state, kinematics, dt):
        """`update_strength` on the EOS's numpy methods and the general loops, with
        `flow_stress_into` (the path of a material without kernels; the compiled pass gives
        the same result to the bit for the built-in laws, `tests/test_materials.py`)."""
        state.pressure[...] = self.eos.pressure(state.density, None)
        state.sound_speed[...] = self.wave_speed(state.density)
        if kinematics is not None and dt != 0.0:
            self.return_map(state, kinematics.full_velocity_gradient, dt, kinematics)

    def return_map(self, state, full_velocity_gradient, dt, kinematics=None) -> None:
        """Steps 1-4 of the class docstring on the state's tensors, in place (compiled loops;
        the flow stress is the subclass's)."""
        gradient = np.ascontiguousarray(full_velocity_gradient, dtype=np.float64)
        n = gradient.shape[0]
        trial = scratch_array(kinematics, "trial_stress", (n, 3, 3))
        equivalent = scratch_array(kinematics, "trial_equivalent_stress", (n,))
        rate = scratch_array(kinematics, "effective_strain_rate", (n,))
        yield_stress = scratch_array(kinematics, "flow_stress", (n,))
        _jaumann_trial_stress(gradient, state.deviatoric_stress, self.shear_modulus, float(dt), trial, equivalent, rate)
        self.flow_stress_into(state.plastic_strain, rate, state.temperature, yield_stress)
        _radial_return(gradient, trial, equivalent, yield_stress, state.density, self.shear_modulus, float(dt),
                       self.taylor_quinney / self.specific_heat, state.deviatoric_stress, state.plastic_strain,
                       state.plastic_work, state.temperature)

    def elastic_energy(self, state) -> np.ndarray:
        """Stored elastic energy per particle [J]: ``S:S / (4 mu)`` per unit current volume,
        and the EOS's `EOS.energy_potential` per unit mass (``K (J - 1 - ln J) / rho_0`` for the
        linear bulk law, ``J = rho_0 / rho``)."""
        volume = state.mass / state.density
        deviatoric = np.einsum("nij,nij->n", state.deviatoric_stress, state.deviatoric_stress) / (4.0 * self.shear_modulus)
        volumetric = self.eos.energy_potential(state.density)
        if self.failure is not None:  # a failed particle takes no tension: no energy stored in it
            ratio = self.eos.reference_density / state.density
            volumetric = np.where((state.damage >= FAILED) & (ratio > 1.0), 0.0, volumetric)
        return deviatoric * volume + volumetric * state.mass

    def energy_terms(self, state):
        plastic = float((state.mass * state.plastic_work).sum())
        terms = {"elastic": float(self.elastic_energy(state).sum()), "plastic_work": plastic}
        if self.failure is not None:
            terms["released by failure"] = float(np.dot(state.mass, state.failure_energy))
        return terms

    def deposit_heat(self, state, specific_heat):
        _add_scaled(state.temperature, specific_heat, 1.0 / self.specific_heat)


@frozen(kw_only=True)
class JohnsonCook(J2Plasticity):
    """Thermo-elasto-viscoplastic solid with Johnson-Cook flow stress (Johnson & Cook 1983;
    Batra & Zhang 2008, eq. 3.7), on the update of `J2Plasticity`:

        sigma_Y = (A + B eps_p**n)(1 + C ln(max(rate / rate_0, 1)))(1 - T***m)

    Rates below the reference rate are clamped to it (no softening from ``ln`` < 0); ``T*``
    is clamped to [0, 1].
    """

    yield_stress: float = field(converter=float, validator=validators.gt(0.0))  # A [Pa]
    hardening_modulus: float = field(converter=float, validator=validators.ge(0.0))  # B [Pa]
    hardening_exponent: float = field(converter=float, validator=validators.gt(0.0))  # n [-]
    strain_rate_coefficient: float = field(default=0.0, converter=float, validator=validators.ge(0.0))  # C [-]
    thermal_exponent: float = field(default=1.0, converter=float, validator=validators.gt(0.0))  # m [-]
    melt_temperature: float = field(converter=float, validator=_above_room_temperature)  # T_melt [K]
    reference_strain_rate: float = field(default=1.0, converter=float, validator=validators.gt(0.0))  # [1/s]

    @classmethod
    def low_strength_4340_steel(cls, **overrides) -> "JohnsonCook":
        """The paper's low-strength 4340 steel (Batra & Zhang 2008, section 4.2)."""
        values = dict(
            eos=LinearBulk(bulk_modulus=169.1e9, reference_density=7830.0),
            shear_modulus=82.9e9, yield_stress=792e6, hardening_modulus=510e6, hardening_exponent=0.26,
            strain_rate_coefficient=0.014, thermal_exponent=1.03, room_temperature=293.0,
            melt_temperature=1293.0, reference_strain_rate=1.0, specific_heat=460.0,
        )
        values.update(overrides)
        return cls(**values)

    def flow_stress(self, plastic_strain, strain_rate, temperature) -> np.ndarray:
        """sigma_Y (eq. 3.7), with the clamps of the class docstring."""
        return flow_stress_johnson_cook(self, plastic_strain, strain_rate, temperature)

    # The law's own scalar functions (`meshfree.strength`): one Johnson-Cook kernel for both.
    flow_stress_kernel = staticmethod(JohnsonCookFlowStress.kernel)
    elastic_floor_kernel = staticmethod(JohnsonCookFlowStress.elastic_floor)

    @property
    def flow_stress_parameters(self):
        return (self.yield_stress, self.hardening_modulus, self.hardening_exponent, self.strain_rate_coefficient,
                self.reference_strain_rate, self.thermal_exponent, self.room_temperature, self.melt_temperature)


@frozen(kw_only=True)
class VonMisesLinearHardening(J2Plasticity):
    """Rate- and temperature-independent von Mises plasticity with linear isotropic
    hardening, ``sigma_Y = yield_stress + hardening_modulus * eps_p`` (the bilinear law of the
    Wilkins & Guinan 1973 copper Taylor bar, J. Appl. Phys. 44:1200, used as a benchmark by
    Simo & Hughes, Computational Inelasticity, 1998)."""

    yield_stress: float = field(converter=float, validator=validators.gt(0.0))  # sigma_Y0 [Pa]
    hardening_modulus: float = field(default=0.0, converter=float, validator=validators.ge(0.0))  # H [Pa]

    def flow_stress(self, plastic_strain, strain_rate, temperature) -> np.ndarray:
        return self.yield_stress + self.hardening_modulus * plastic_strain

    flow_stress_kernel = staticmethod(LinearHardeningFlowStress.kernel)
    elastic_floor_kernel = staticmethod(LinearHardeningFlowStress.elastic_floor)

    @property
    def flow_stress_parameters(self):
        return (self.yield_stress, self.hardening_modulus)


@frozen(kw_only=True)
class Solid(J2Plasticity):
    """A J2 solid composed of an ``eos`` (any of the density alone with an energy potential)
    and a ``strength`` (any `FlowStress`), with `J2Plasticity`'s ``shear_modulus``,
    ``specific_heat``, ``room_temperature``, ``taylor_quinney`` and ``failure``. Its update is
    `J2Plasticity`'s, compiled from the two components' kernels (`meshfree.specialise`)."""

    strength: FlowStress = field(validator=validators.instance_of(FlowStress))

    @property
    def melt_temperature(self):
        """The strength's melting temperature, where it has one (the Taylor scene checks the
        rod's temperature against it; failure criteria read it)."""
        return getattr(self.strength, "melt_temperature", None)

    def flow_kernels(self):
        kernel = kernel_of(type(self.strength), "kernel", "flow_stress")
        return kernel, (type(self.strength).elastic_floor if kernel is not None else None)

    @property
    def flow_stress_parameters(self):
        return self.strength.parameters

    def flow_stress(self, plastic_strain, strain_rate, temperature):
        return self.strength.flow_stress(plastic_strain, strain_rate, temperature)


# ---------------------------------------------------------------------- compiled loops
@numba.njit(cache=True)
def _in_plane_trial(L00, L01, L10, L11, L22, s00, s01, s10, s11, s22, shear_modulus, dt):
    """The trial deviatoric stress of `_jaumann_trial_stress` for a velocity gradient and a
    stress with no out-of-plane shear: the spin is a rotation in the (0, 1) plane,
    A_01 = -A_10 = a, and Q = I + 2 (A + A A) / (1 + a**2) in that plane. Returns its five
    non-zero components, its von Mises equivalent and the effective strain rate."""
    volumetric = (L00 + L11 + L22) / 3.0
    d00, d11, d22 = L00 - volumetric, L11 - volumetric, L22 - volumetric
    d01 = 0.5 * (L01 + L10)
    a = 0.25 * dt * (L01 - L10)
    factor = 2.0 / (1.0 + a * a)
    q00 = 1.0 - factor * a * a
    q01 = factor * a
    # Q = [[q00, q01], [-q01, q00]]; S* = Q S Q^T + 2 mu dt dev(D) in the plane.
    qs00 = q00 * s00 + q01 * s10
    qs01 = q00 * s01 + q01 * s11
    qs10 = -q01 * s00 + q00 * s10
    qs11 = -q01 * s01 + q00 * s11
    scale = 2.0 * shear_modulus * dt
    t00 = qs00 * q00 + qs01 * q01 + scale * d00
    t01 = -qs00 * q01 + qs01 * q00 + scale * d01
    t10 = qs10 * q00 + qs11 * q01 + scale * d01
    t11 = -qs10 * q01 + qs11 * q00 + scale * d11
    t22 = s22 + scale * d22
    trace = (t00 + t11 + t22) / 3.0
    t00 -= trace
    t11 -= trace
    t22 -= trace
    s2 = t00 * t00 + t01 * t01 + t10 * t10 + t11 * t11 + t22 * t22
    d2 = d00 * d00 + 2.0 * d01 * d01 + d11 * d11 + d22 * d22
    return t00, t01, t10, t11, t22, np.sqrt(1.5 * s2), np.sqrt(2.0 / 3.0 * d2)


@numba.njit(cache=True)
def _in_plane_trial_stress(p, gradient, stress, shear_modulus, dt, trial, equivalent, rate):
    """`_jaumann_trial_stress` of one particle whose velocity gradient and stress have no
    out-of-plane shear (planar and axisymmetric motion), by `_in_plane_trial`."""
    t00, t01, t10, t11, t22, equivalent[p], rate[p] = _in_plane_trial(
        gradient[p, 0, 0], gradient[p, 0, 1], gradient[p, 1, 0], gradient[p, 1, 1], gradient[p, 2, 2],
        stress[p, 0, 0], stress[p, 0, 1], stress[p, 1, 0], stress[p, 1, 1], stress[p, 2, 2], shear_modulus, dt)
    for i in range(3):
        for j in range(3):
            trial[p, i, j] = 0.0
    trial[p, 0, 0], trial[p, 0, 1], trial[p, 1, 0], trial[p, 1, 1], trial[p, 2, 2] = t00, t01, t10, t11, t22


@numba.njit(cache=True)
def _general_trial_stress(p, gradient, stress, shear_modulus, dt, trial, equivalent, rate):
    """`_jaumann_trial_stress` of one particle, any velocity gradient."""
    d = np.empty((3, 3))
    a = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            d[i, j] = 0.5 * (gradient[p, i, j] + gradient[p, j, i])
            a[i, j] = 0.25 * dt * (gradient[p, i, j] - gradient[p, j, i])
    volumetric = (d[0, 0] + d[1, 1] + d[2, 2]) / 3.0
    for i in range(3):
        d[i, i] -= volumetric
    norm_a = 0.0
    for i in range(3):
        for j in range(3):
            norm_a += a[i, j] * a[i, j]
    factor = 2.0 / (1.0 + 0.5 * norm_a)
    q = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            aa = 0.0
            for k in range(3):
                aa += a[i, k] * a[k, j]
            q[i, j] = (1.0 if i == j else 0.0) + factor * (a[i, j] + aa)
    qs = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            s = 0.0
            for k in range(3):
                s += q[i, k] * stress[p, k, j]
            qs[i, j] = s
    trace = 0.0
    for i in range(3):
        for j in range(3):
            s = 0.0
            for k in range(3):
                s += qs[i, k] * q[j, k]
            trial[p, i, j] = s + 2.0 * shear_modulus * dt * d[i, j]
        trace += trial[p, i, i]
    # Remove the round-off trace, so that S stays deviatoric over millions of steps.
    for i in range(3):
        trial[p, i, i] -= trace / 3.0
    s2 = 0.0
    d2 = 0.0
    for i in range(3):
        for j in range(3):
            s2 += trial[p, i, j] * trial[p, i, j]
            d2 += d[i, j] * d[i, j]
    equivalent[p] = np.sqrt(1.5 * s2)
    rate[p] = np.sqrt(2.0 / 3.0 * d2)


@numba.njit(cache=True)
def _in_plane(p, gradient, stress):
    """Whether particle p's velocity gradient and stress have no out-of-plane shear."""
    # One sum of magnitudes (zero exactly when all eight are; NaN takes the general path)
    # instead of eight branches: the test is taken for every particle of every step.
    out_of_plane = (abs(gradient[p, 0, 2]) + abs(gradient[p, 2, 0]) + abs(gradient[p, 1, 2]) + abs(gradient[p, 2, 1])
                    + abs(stress[p, 0, 2]) + abs(stress[p, 1, 2]) + abs(stress[p, 2, 0]) + abs(stress[p, 2, 1]))
    return out_of_plane == 0.0


@numba.njit(cache=True)
def _in_plane_power_and_energy(s00, s01, s10, s11, s22, L00, L01, L10, L11, L22):
    """S:D and S:S of an in-plane stress, term by term in the order `_return_of` sums its
    nine (the four it adds besides are exact zeros)."""
    power = s00 * 0.5 * (L00 + L00)
    power += s01 * 0.5 * (L01 + L10)
    power += s10 * 0.5 * (L10 + L01)
    power += s11 * 0.5 * (L11 + L11)
    power += s22 * 0.5 * (L22 + L22)
    energy = s00 * s00
    energy += s01 * s01
    energy += s10 * s10
    energy += s11 * s11
    energy += s22 * s22
    return power, energy


@numba.njit(cache=True)
def _trial_stress_of(p, gradient, stress, shear_modulus, dt, trial, equivalent, rate):
    if _in_plane(p, gradient, stress):
        _in_plane_trial_stress(p, gradient, stress, shear_modulus, dt, trial, equivalent, rate)
    else:
        _general_trial_stress(p, gradient, stress, shear_modulus, dt, trial, equivalent, rate)


@numba.njit(cache=True, parallel=True)
def _jaumann_trial_stress(gradient, stress, shear_modulus, dt, trial, equivalent, rate):
    """Objective trial deviatoric stress ``S* = Q S Q^T + 2 mu dev(D) dt`` with the
    Hughes-Winget rotation ``Q = I + 2 (A + A A) / (1 + A:A / 2)``, ``A = dt W / 2``; its von
    Mises equivalent sqrt(3/2 S*:S*) and the effective strain rate sqrt(2/3 dev(D):dev(D))
    (see `J2Plasticity`)."""
    for p in numba.prange(gradient.shape[0]):
        _trial_stress_of(p, gradient, stress, shear_modulus, dt, trial, equivalent, rate)


@numba.njit(cache=True)
def _return_of(p, gradient, trial, equivalent, yield_stress, density, shear_modulus, dt, heating, stress,
               plastic_strain, plastic_work, temperature):
    """`_radial_return` of one particle with its flow stress ``yield_stress``."""
    power_before = 0.0
    energy_before = 0.0
    for i in range(3):
        for j in range(3):
            power_before += stress[p, i, j] * 0.5 * (gradient[p, i, j] + gradient[p, j, i])
            energy_before += stress[p, i, j] * stress[p, i, j]
    plastic = equivalent[p] > yield_stress
    scale = yield_stress / equivalent[p] if plastic else 1.0
    power_after = 0.0
    energy_after = 0.0
    for i in range(3):
        for j in range(3):
            value = scale * trial[p, i, j]
            stress[p, i, j] = value
            power_after += value * 0.5 * (gradient[p, i, j] + gradient[p, j, i])
            energy_after += value * value
    if plastic:
        plastic_strain[p] += (equivalent[p] - yield_stress) / (3.0 * shear_modulus)
        work = (0.5 * (power_before + power_after) * dt
                - (energy_after - energy_before) / (4.0 * shear_modulus)) / density[p]
        plastic_work[p] += work
        temperature[p] += heating * work


@numba.njit(cache=True, parallel=True)
def _radial_return(gradient, trial, equivalent, yield_stress, density, shear_modulus, dt, heating, stress,
                   plastic_strain, plastic_work, temperature):
    """Steps 2-4 of `J2Plasticity`: S = min(sigma_Y / S_eq, 1) S*, the plastic strain
    increment, and in a plastic step the plastic work (trapezoidal stress power less the
    change of S:S / (4 mu)) per unit mass, of which ``heating`` = beta / C raises T."""
    for p in numba.prange(gradient.shape[0]):
        _return_of(p, gradient, trial, equivalent, yield_stress[p], density, shear_modulus, dt, heating, stress,
                   plastic_strain, plastic_work, temperature)


@numba.njit(cache=True, parallel=True)
def _no_tension_where_failed(pressure, damage):
    for p in numba.prange(pressure.size):
        if damage[p] >= FAILED and pressure[p] < 0.0:
            pressure[p] = 0.0



@numba.njit(cache=True, parallel=True)
def _add_flow_work(stress, plastic_strain, strain_before, density, flow_work):
    """flow_work += sqrt(3/2 S:S) (eps_p - eps_p,before) / rho (eq. 3.5, rectangle rule)."""
    for i in numba.prange(flow_work.size):
        increment = plastic_strain[i] - strain_before[i]
        if increment != 0.0:
            norm = 0.0
            for a in range(3):
                for b in range(3):
                    norm += stress[i, a, b] * stress[i, a, b]
            flow_work[i] += np.sqrt(1.5 * norm) * increment / density[i]

@numba.njit(cache=True, parallel=True)
def _add_scaled(target, values, factor):
    for p in numba.prange(target.size):
        target[p] += factor * values[p]
