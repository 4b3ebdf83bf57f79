"""The compiled step of `TotalLagrangian` for a one-dimensional gas (the Noh scenes).

`TotalLagrangian` evaluates the balance laws (`meshfree.balance`) through the generic
components: `MappedDerivatives`, the geometry's curvature terms, the artificial viscosity
and the smoother, each a handful of numpy operations per step. Each component states by
contract, not by its type, that the step may write its arithmetic out: for a gas in one
coordinate whose geometry declares ``standard_curvature`` (`Planar(1)`, `CylindricalRadial`,
`SphericalRadial`) of any material without strength, with an artificial viscosity that gives a
``pressure_kernel`` (`CompressionViscosity`; or none), a smoother that gives a
``velocity_relaxation`` (velocity-only `ConservativeSmoothing`; or none) and boundaries that
need no ``adjust_stress``, `GasWorkspace` runs the same step in compiled loops over the
reference pairs, on buffers allocated once:

1. ``_gas_kinematics``: F = dx/dX from the reference gradient weights (mirror images at
   -R), det F and F^-1, J with the hoop stretch R / R0 (dR/dR0 on the axis), rho_0 / J,
   ``h_0 abs(det F)``, the velocity gradient grad_X U F^-1, div U with its curvature terms and the
   (n, 3, 3) physical velocity gradient (`meshfree.balance`, `meshfree.geometry`);
2. ``compression_pressure`` (`meshfree.formulations._gas_loops`, specialised for the
   viscosity's kernel): the viscous pressure q (`CompressionViscosity`);
   ``_gas_rates``: its acceleration -grad q / rho and heating -q div U / rho, and
   de/dt = -P div U / rho + heating (eq. 4.3);
3. the material's update (`IdealGas`: compiled from its EOS's kernel);
4. ``_gas_acceleration``: dU/dt = -grad P / rho + the viscous acceleration (eq. 4.2);
5. ``_shepard_average`` and ``_relax``: conservative smoothing of the velocity (eq. 3.23),
   with the kinetic energy it removes deposited as heat where the smoother asks for it.

Every sum runs over the pairs in the order the generic path takes them, with the same
operations, so the two paths agree to round-off (the totals of the energy deposit are summed
in another order); `tests/formulations/test_gas.py` compares them step by step. Any other
scene takes the generic path; ``TotalLagrangian(compiled=False)`` forces it.
"""

from __future__ import annotations

import numba
import numpy as np

from ..derivatives import MappedDerivatives
from ..materials import Kinematics
from ..specialise import declared_for, kernel_of, specialised
from .collocation import CollocationWorkspace

__all__ = ["GasWorkspace", "compiled_gas_step_refusal", "compiled_gas_component_refusal"]


def _viscosity_kernel(viscosity):
    """The viscosity's pressure kernel where it stands for its own ``viscous_pressure`` (a
    subclass that overrides the numpy method below the kernel's class has none)."""
    return kernel_of(type(viscosity), "pressure_kernel", "viscous_pressure")


def viscous_pressure_loops(viscosity):
    """The compiled loops of ``viscosity``'s pressure kernel (`meshfree.specialise`)."""
    return specialised("meshfree.formulations._gas_loops", (("viscous_pressure", _viscosity_kernel(viscosity)),))


def compiled_gas_step_refusal(formulation, state, geometry, material, smoother, boundaries=()) -> str | None:
    """Why the compiled gas step cannot run this scene (None: it can). The material is any
    without strength: the step calls its ``update`` (compiled where its EOS gives a kernel,
    `meshfree.materials.compiled_loops`)."""
    balance = formulation.balance
    if not formulation.total:
        return "the basis is rebuilt every step (updated Lagrangian)"
    if "deviatoric_stress" in state:
        return "the material carries a deviatoric stress"
    if geometry.dim != 1:
        return f"{geometry.name} is not one-dimensional"
    if not declared_for(type(geometry), "standard_curvature", geometry.CURVATURE_METHODS):
        return (f"{geometry.name} does not declare standard_curvature for its own {', '.join(geometry.CURVATURE_METHODS)}"
                f" (`meshfree.geometry.Geometry.standard_curvature`), which the step writes out")
    if not balance.energy or balance.heat_conduction is not None:
        return "the energy balance is off or carries heat conduction"
    for index, boundary in enumerate(boundaries):
        if "adjust_stress" in boundary.needs_hooks:
            return f"boundary {index} ({type(boundary).__name__}) needs adjust_stress, which the compiled step does not call"
    return compiled_gas_component_refusal(balance, smoother)


def compiled_gas_component_refusal(balance, smoother) -> str | None:
    """Why a component keeps a scene that the compiled gas step fits off it (None: none
    does): a viscosity without a pressure kernel, a smoother other than the velocity-only
    `ConservativeSmoothing` (whose relaxation the step writes out). Such a scene runs on the
    generic path, and its summary says so (`meshfree.accounts`)."""
    viscosity = balance.artificial_viscosity
    if viscosity is not None and (viscosity.pairwise or _viscosity_kernel(viscosity) is None):
        return f"{viscosity.name} gives no pressure_kernel of the local compression (or sums over pairs)"
    if smoother is not None and (kernel_of(type(smoother), "velocity_relaxation", "apply") is None
                                 or smoother.velocity_relaxation is None):
        return (f"{type(smoother).__name__} gives no velocity_relaxation for its own apply "
                f"(`meshfree.smoothers.Smoother.velocity_relaxation`: a Shepard relaxation of the velocity alone)")
    return None


class GasWorkspace(CollocationWorkspace):
    """`CollocationWorkspace` of `TotalLagrangian` with the compiled gas step (module
    docstring). ``derivatives`` is built on demand (the step itself does not need it)."""

    def __init__(self, formulation, state, geometry, basis, material, boundaries, smoother):
        self._positions = state.position
        self._stale = True
        self._mapped = None
        self._pairs = None
        super().__init__(formulation, state, geometry, basis, material, boundaries, smoother)

    # ------------------------------------------------------------------ derivatives on demand
    @property
    def derivatives(self):
        if self._stale or self._mapped is None:
            self._mapped = MappedDerivatives(self.reference["derivatives"], self._positions)
            self._stale = False
        return self._mapped

    @derivatives.setter
    def derivatives(self, value):
        self._mapped, self._stale = value, False

    # ------------------------------------------------------------------ set-up
    def _build_pairs(self, state) -> None:
        """The reference pairs of the real particles as compiled loops read them: the real
        particle behind each neighbour, the sign of a vector's image (-1 for a mirror), the
        gradient weights and the kernel weights of the smoothing average."""
        reference = self.reference["derivatives"]
        operators, cloud = reference.operators, reference.cloud
        n = state.particle_count
        offsets = np.ascontiguousarray(operators.neighbors.offsets[: n + 1])
        pairs = int(offsets[-1])
        indices = operators.neighbors.indices[:pairs]
        mirror = indices >= n
        source = indices.astype(np.int64)
        source[mirror] = cloud.sources[indices[mirror] - n]
        self._pairs = {
            "offsets": offsets.astype(np.uint64),
            "source": source.astype(np.uint32),
            "sign": np.where(mirror, -1.0, 1.0),
            "gradient": np.ascontiguousarray(operators.weights[0, :pairs]),
            "average": np.ascontiguousarray(cloud.volumes[indices] * operators.pair_w[:pairs]),
        }
        self.deformation_gradient = np.zeros(n)
        self.determinant = np.zeros(n)
        self.inverse_deformation = np.zeros(n)
        self.velocity_gradient = np.zeros((n, 1, 1))
        self.full_velocity_gradient = np.zeros((n, 3, 3))
        self.divergence = np.zeros(n)
        self.folded_flags = np.zeros(n, dtype=np.bool_)
        self.viscous_pressure = np.zeros(n)
        self.viscous_acceleration = np.zeros((n, 1))
        self.energy_rate = np.zeros(n)
        self.smoothed = np.zeros(n)
        self.folded_count = 0
        self.kinematics = Kinematics(velocity_gradient=self.velocity_gradient,
                                     full_velocity_gradient=self.full_velocity_gradient,
                                     divergence=self.divergence, on_axis=self.on_axis)
        geometry = self.geometry
        self._curved = int(geometry.curved_directions)

    # ------------------------------------------------------------------ the system interface
    def prepare(self, state, dt=None) -> None:
        if self.reference is None:
            self._prepare_total(state)  # builds the reference basis (time 0)
            self._build_pairs(state)
        pairs, reference = self._pairs, self.reference
        self.folded_count = _gas_kinematics(
            state.position, state.velocity, reference["position"], self.on_axis, pairs["offsets"], pairs["source"],
            pairs["sign"], pairs["gradient"], reference["density"], reference["smoothing_length"], self._curved,
            self.deformation_gradient, self.determinant, self.inverse_deformation, state.density,
            state.smoothing_length, self.velocity_gradient, self.full_velocity_gradient, self.divergence,
            self.folded_flags,
        )
        self._stale = True

    def _rates(self, state) -> None:
        viscosity = self.balance.artificial_viscosity
        viscous = viscosity is not None and viscous_pressure_loops(viscosity).compression_pressure(
            state.density, state.smoothing_length, state.sound_speed, self.velocity_gradient,
            viscosity.kernel_parameters, self.viscous_pressure)
        pairs = self._pairs
        _gas_rates(state.density, state.pressure, self.viscous_pressure, viscous, self.divergence,
                   self.inverse_deformation, pairs["offsets"], pairs["source"], pairs["gradient"],
                   self.viscous_acceleration, self.energy_rate)
        self._viscous_on = bool(viscous)
        self.viscous = (self.viscous_acceleration if viscous else 0.0, None)

    def first_order_rates(self, state) -> dict:
        self._rates(state)
        return {"specific_energy": self.energy_rate}

    def acceleration(self, state, out) -> None:
        pairs = self._pairs
        _gas_acceleration(state.density, state.pressure, self.inverse_deformation, pairs["offsets"], pairs["source"],
                          pairs["gradient"], self.viscous_acceleration, self._viscous_on, out)
        self.add_boundary_accelerations(state, out)

    def _smooth(self, state) -> None:
        pairs, smoother = self._pairs, self.smoother
        _shepard_average(state.velocity, pairs["offsets"], pairs["source"], pairs["sign"], pairs["average"],
                         self.smoothed)
        coefficient, conserve_energy = smoother.velocity_relaxation
        _relax(state.velocity, self.smoothed, coefficient, conserve_energy, state.mass, state.specific_energy)

    def problem(self, state):
        if self.folded_count:
            particle = int(np.flatnonzero(self.folded_flags)[0])
            return particle, "deformation gradient", (
                f"det F = {float(self.determinant[particle]):.3g} <= 0: the particles around it have changed order"
            )
        return None


# ---------------------------------------------------------------------- compiled loops
# No fastmath: every product and sum is the generic path's, in its order.
@numba.njit(cache=True, parallel=True)
def _gas_kinematics(position, velocity, reference_position, on_axis, offsets, source, sign, gradient, rho0, h0,
                    curved, F, determinant, inverse, density, smoothing_length, velocity_gradient, full, divergence,
                    folded):
    """Per particle (module docstring, item 1); returns how many have det F <= 0 (their
    F^-1 is taken as 1, as `MappedDerivatives` does)."""
    n = position.shape[0]
    count = 0
    for i in numba.prange(n):
        f = 0.0
        g = 0.0
        for p in range(offsets[i], offsets[i + 1]):
            k = source[p]
            f += gradient[p] * (sign[p] * position[k, 0])
            g += gradient[p] * (sign[p] * velocity[k, 0])
        F[i] = f
        determinant[i] = f
        folded[i] = not f > 0.0
        if folded[i]:
            count += 1
            inv = 1.0
        else:
            inv = 1.0 / f
        inverse[i] = inv
        L = g * inv
        ratio = f
        hoop = 0.0
        if curved:
            if on_axis[i]:
                stretch = f
                hoop = L
            else:
                stretch = position[i, 0] / reference_position[i, 0]
                hoop = velocity[i, 0] / position[i, 0]
            ratio = ratio * stretch if curved == 1 else ratio * (stretch * stretch)
        density[i] = rho0[i] / ratio
        smoothing_length[i] = h0[i] * abs(f)
        velocity_gradient[i, 0, 0] = L
        divergence[i] = L + curved * hoop if curved else L + 0.0
        for a in range(3):
            for b in range(3):
                full[i, a, b] = 0.0
        full[i, 0, 0] = L
        if curved:
            full[i, 2, 2] = hoop
            if curved == 2:
                full[i, 1, 1] = hoop
    return count


@numba.njit(cache=True, parallel=True)
def _gas_rates(density, pressure, q, viscous, divergence, inverse, offsets, source, gradient, viscous_acceleration,
               energy_rate):
    """With a viscous pressure: dU/dt = -grad q / rho and its heating -q div U / rho; then
    de/dt = -P div U / rho + heating (eq. 4.3)."""
    for i in numba.prange(density.size):
        heating = 0.0
        if viscous:
            g = 0.0
            for p in range(offsets[i], offsets[i + 1]):
                g += gradient[p] * q[source[p]]
            viscous_acceleration[i, 0] = -(g * inverse[i]) / density[i]
            heating = -q[i] / density[i] * divergence[i]
        energy_rate[i] = -pressure[i] / density[i] * divergence[i] + heating


@numba.njit(cache=True, parallel=True)
def _gas_acceleration(density, pressure, inverse, offsets, source, gradient, viscous_acceleration, viscous, out):
    """dU/dt = -grad P / rho (+ the viscous acceleration) (eq. 4.2)."""
    for i in numba.prange(density.size):
        g = 0.0
        for p in range(offsets[i], offsets[i + 1]):
            g += gradient[p] * pressure[source[p]]
        value = -(g * inverse[i]) / density[i]
        out[i, 0] = value + viscous_acceleration[i, 0] if viscous else value + 0.0


@numba.njit(cache=True, parallel=True)
def _shepard_average(velocity, offsets, source, sign, weights, out):
    """sum_j U_j W_ij V_j / sum_j W_ij V_j over the reference pairs (eq. 3.23)."""
    for i in numba.prange(out.size):
        total = 0.0
        norm = 0.0
        for p in range(offsets[i], offsets[i + 1]):
            total += weights[p] * (sign[p] * velocity[source[p], 0])
            norm += weights[p] * 1.0
        out[i] = total / norm


@numba.njit(cache=True)
def _relax(velocity, average, coefficient, conserve_energy, mass, specific_energy):
    """U += a_cs (average - U) (eq. 3.23); with ``conserve_energy`` the kinetic energy lost
    is put back as heat where it was lost, scaled so that the total heat is the total loss
    (`ConservativeSmoothing`)."""
    n = average.size
    total_released = 0.0
    total_gained = 0.0
    for i in range(n):
        before = 0.5 * (velocity[i, 0] * velocity[i, 0])
        velocity[i, 0] += coefficient * (average[i] - velocity[i, 0])
        released = before - 0.5 * (velocity[i, 0] * velocity[i, 0])
        average[i] = released  # reused: the average is no longer needed
        total_released += mass[i] * released
        total_gained += mass[i] * max(released, 0.0)
    if conserve_energy and total_gained > 0.0 and total_released > 0.0:
        scale = total_released / total_gained
        for i in range(n):
            specific_energy[i] += max(average[i], 0.0) * scale
