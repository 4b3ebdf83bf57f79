"""The collocation formulations of the paper: the balance laws (`meshfree.balance`) evaluated
at every particle with derivatives from the basis builder (Batra & Zhang 2008, section 3).

- `UpdatedLagrangian`: the basis is rebuilt on the current positions every step, with
  mirror particles across the axis where the symmetry boundary asks for them, on reused
  neighbour lists (`meshfree.neighbors.NeighborCache`); the density is integrated from
  eq. 3.1.
- `TotalLagrangian`: the basis is built once on the reference (initial) positions X, with
  fixed neighbours. Current gradients follow by the chain rule ``grad_x f = grad_X f . F^-1``
  with ``F = dx/dX`` from the same basis; the density is ``rho_0 / J`` and the smoothing
  length ``h_0 |det F|**(1/d)`` (`meshfree.balance` module docstring).

Both keep an account of the kinetic energy that the velocity conditions, the smoother and
the contact resets remove (``removed by ...`` in `Simulation.energy_account`).
"""

from __future__ import annotations

import numpy as np
from attrs import field, frozen, validators

from ..balance import BalanceLaws
from ..components import boolean
from ..integrators import kinetic_energy
from ..derivatives import Derivatives, MappedDerivatives, mirrored_cloud
from ..neighbors import NeighborCache
from .base import Formulation, Workspace

__all__ = ["UpdatedLagrangian", "TotalLagrangian", "CollocationWorkspace"]


@frozen(kw_only=True)
class _Collocation(Formulation):
    #: `CollocationWorkspace` calls these (the mirrored cloud across the symmetry axis is
    #: built from the axis boundary's ``mirror`` flag, not from ``mirror_plane``).
    calls_hooks = frozenset({"initialise", "constrain_velocity", "adjust_stress", "add_acceleration", "after_step",
                             "energy_terms"})

    balance: BalanceLaws = field(factory=BalanceLaws, validator=validators.instance_of(BalanceLaws))
    #: Relative skin of the reused neighbour lists (0 rebuilds them every step).
    neighbor_skin: float = field(default=0.1, converter=float, validator=validators.ge(0.0))
    #: Run the compiled gas step where the scene allows it (`meshfree.formulations.gas`);
    #: False takes the generic path. The two agree to round-off.
    compiled: bool = field(default=True, validator=boolean)

    total = False

    @property
    def reads(self):
        return self.balance.reads

    @property
    def writes(self):
        return self.balance.writes | ({"density", "smoothing_length"} if self.total else set())

    @property
    def evolves(self):
        return self.balance.evolves - ({"density"} if self.total else set())

    def workspace(self, state, *, geometry, basis, material, boundaries, smoother):
        from .gas import GasWorkspace, compiled_gas_component_refusal, compiled_gas_step_refusal

        refusal = compiled_gas_step_refusal(self, state, geometry, material, smoother, boundaries) if self.compiled else ""
        if refusal is None:
            return GasWorkspace(self, state, geometry, basis, material, boundaries, smoother)
        workspace = CollocationWorkspace(self, state, geometry, basis, material, boundaries, smoother)
        if self.compiled and refusal == compiled_gas_component_refusal(self.balance, smoother):
            workspace.slower_path = f"the compiled gas step does not run: {refusal}"
        return workspace


@frozen(kw_only=True)
class UpdatedLagrangian(_Collocation):
    """The paper's scheme: the basis on the current positions (module docstring).

    Parameters
    ----------
    balance : the balance laws (default mass, momentum and energy, no artificial dissipation).
    neighbor_skin : neighbour lists are built with the radius enlarged by this factor and
        reused while no particle can have come into a support unseen.
    compiled : the compiled gas step of `TotalLagrangian` where the scene allows it (no
        effect here: the updated form always takes the generic path).
    """


@frozen(kw_only=True)
class TotalLagrangian(_Collocation):
    """The basis on the reference positions, density from the motion (module docstring).
    Parameters as `UpdatedLagrangian`."""

    total = True

    def check(self, *, material, boundaries, smoother, geometry):
        problems = []
        viscosity = self.balance.artificial_viscosity
        if viscosity is not None and viscosity.pairwise:
            problems.append(
                f"{viscosity.name} (balance) sums over the current neighbour pairs, but {self.name} keeps the "
                f"neighbours of the reference positions: use CompressionViscosity"
            )
        if smoother is not None and "density" in smoother.writes:
            problems.append(
                f"{type(smoother).__name__} (smoother) changes 'density', which {self.name} computes from the "
                f"positions: smooth fields=('velocity',) only"
            )
        return problems


class CollocationWorkspace(Workspace):
    """The current derivatives, kinematics and artificial-viscosity rates of a step, the
    neighbour cache and, for the total-Lagrangian form, the reference basis."""

    def __init__(self, formulation, state, geometry, basis, material, boundaries, smoother):
        self.formulation, self.geometry, self.basis = formulation, geometry, basis
        self.material, self.boundaries, self.smoother = material, tuple(boundaries), smoother
        self.balance = formulation.balance
        self.mirror = any(getattr(boundary, "mirror", False) for boundary in self.boundaries)
        self.neighbor_cache = NeighborCache(skin=formulation.neighbor_skin)
        self.reference = None
        #: Kinetic energy [J] removed by velocity constraints, contact resets and smoothing.
        self.removed_energy: dict[str, float] = {}
        self.prepare(state)
        for boundary in self.boundaries:
            boundary.initialise(state, self.on_axis)
        self._rates(state)

    # ------------------------------------------------------------------ derivatives
    def _derivatives_at(self, state, volumes=None) -> Derivatives:
        cloud = mirrored_cloud(
            state.position, state.mass / state.density if volumes is None else volumes, state.smoothing_length,
            radial_axis=self.geometry.radial_axis if self.mirror else None,
            reach=self.basis.kernel.support * float(state.smoothing_length.max()),
            on_axis=self.on_axis,
        )
        neighbors = self.neighbor_cache.neighbors(
            cloud.points, self.basis.kernel.support * cloud.smoothing_length, key=cloud.sources.tobytes()
        )
        return Derivatives(self.basis, cloud, self.geometry, neighbors)

    def prepare(self, state, dt=None) -> None:
        if self.formulation.total:
            self._prepare_total(state)
            return
        self.on_axis = self.geometry.on_axis(state.position, state.smoothing_length)
        self.derivatives = self._derivatives_at(state)

    def _prepare_total(self, state) -> None:
        """The basis of the reference positions (built at the first call, at t = 0), the
        deformation gradient, and from it the density rho_0 / J and the smoothing length
        h_0 (det F)**(1/d) (`meshfree.balance` module docstring).

        The reference basis weighs the particles by their planar-equivalent volumes D**d in
        the reference coordinates (D the local spacing; `Geometry.particle_spacing`): its sums
        approximate integrals over dX, the measure of the coordinates it differentiates in.
        MSPH and CSPM are exact for any positive weights; plain SPH is not, and ring weights
        would tilt its gradients near the axis (F would not start at the identity)."""
        if self.reference is None:
            self.on_axis = self.geometry.on_axis(state.position, state.smoothing_length)
            spacing = self.geometry.particle_spacing(state.position, state.mass / state.density)
            self.reference = {
                "derivatives": self._derivatives_at(state, volumes=spacing**state.dim),
                "position": state.position.copy(),
                "density": state.density.copy(),
                "smoothing_length": state.smoothing_length.copy(),
            }
        reference = self.reference
        mapped = MappedDerivatives(reference["derivatives"], state.position)
        ratio = self.geometry.volume_ratio(mapped.deformation_gradient, state.position, reference["position"], self.on_axis)
        with np.errstate(divide="ignore", invalid="ignore"):
            state.density[...] = reference["density"] / ratio
        state.smoothing_length[...] = reference["smoothing_length"] * np.abs(mapped.determinant) ** (1.0 / state.dim)
        self.derivatives = mapped

    # ------------------------------------------------------------------ the system interface
    def _account_removal(self, name, before, state) -> None:
        self.removed_energy[name] = self.removed_energy.get(name, 0.0) + before - kinetic_energy(state)

    def constrain_velocity(self, state, kick=0.0) -> None:
        before = kinetic_energy(state)
        for boundary in self.boundaries:
            boundary.constrain_velocity(state, self.on_axis)
        self._account_removal("velocity constraints", before, state)

    def _rates(self, state) -> None:
        self.kinematics = self.balance.kinematics(state, self.derivatives, self.geometry, self.on_axis)
        self.divergence = self.kinematics.divergence
        self.viscous = self.balance.viscous_rates(state, self.derivatives, self.geometry, self.kinematics)

    def first_order_rates(self, state) -> dict:
        self._rates(state)
        return self.balance.first_order_rates(state, self.derivatives, self.geometry, self.kinematics, self.viscous[1],
                                              density=not self.formulation.total)

    def update_material(self, state, dt) -> None:
        self.material.update(state, self.kinematics, dt)

    def acceleration(self, state, out) -> None:
        out[...] = self.balance.acceleration(
            state, self.derivatives, self.geometry, self.on_axis, self.viscous[0],
            lambda stress: self._adjust_stress(state, stress),
        )
        self.add_boundary_accelerations(state, out)

    def _adjust_stress(self, state, stress) -> None:
        for boundary in self.boundaries:
            boundary.adjust_stress(state, stress, self.derivatives, self.on_axis)

    def after_step(self, state) -> None:
        if self.smoother is not None:
            # A smoother that deposits what it removes as internal energy loses none.
            deposits = getattr(self.smoother, "conserve_energy", False)
            before = None if deposits else kinetic_energy(state)
            self._smooth(state)
            if before is not None:
                self._account_removal("smoothing", before, state)
        before = kinetic_energy(state)
        for boundary in self.boundaries:
            boundary.after_step(state, self.on_axis)
        self._account_removal("contact resets", before, state)

    def _smooth(self, state) -> None:
        self.smoother.apply(state, self.derivatives)

    def problem(self, state):
        folded = getattr(self.derivatives, "folded", ())
        if len(folded):
            particle = int(folded[0])
            return particle, "deformation gradient", (
                f"det F = {float(self.derivatives.determinant[particle]):.3g} <= 0: "
                f"the particles around it have changed order"
            )
        return None

    def energy_terms(self, state):
        return {f"removed by {name}": value for name, value in self.removed_energy.items()}

    def memory(self) -> dict:
        return {**super().memory(), "removed_energy": dict(self.removed_energy),
                "neighbor_cache": self.neighbor_cache.memory()}

    def restore_memory(self, state, memory) -> None:
        # The lists first, so that the kinematics are taken on the lists of the original run.
        self.neighbor_cache.restore_memory(memory["neighbor_cache"])
        self.prepare(state)
        self._rates(state)
        self.on_axis[...] = memory["on_axis"]
        self.divergence[...] = memory["divergence"]  # in place: the kinematics hold this array
        self.removed_energy = {name: float(value) for name, value in memory["removed_energy"].items()}
