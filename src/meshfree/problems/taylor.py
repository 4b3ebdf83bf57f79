"""The Taylor impact test: a steel rod on a rigid, smooth anvil (Batra & Zhang 2008,
section 4.2; the House-Lewis tests of its Table 1).

Lengths and radii are measured at particle centres: the paper's lattice puts particles on the
axis and on every surface, so the outermost centres are the surfaces.
"""

from __future__ import annotations

import csv
from importlib import resources

import numpy as np

from .. import basis as basis_module
from ..balance import BalanceLaws
from ..boundaries import RigidAnvil, SymmetryAxis, TractionFree
from ..geometry import Axisymmetric
from ..kernels import RevisedGaussian
from ..materials import JohnsonCook
from ..simulation import Simulation
from ..smoothers import ConservativeSmoothing
from ..timestepping import CourantTimeStep

__all__ = ["TEST_TABLE", "rod_lattice", "build", "History", "summarise", "undeformed_length"]

BASES = {"msph": basis_module.MSPH, "cspm": basis_module.CSPM, "sph": basis_module.SPH}


def _read_table(name):
    with resources.files(__package__).joinpath("data", name).open() as handle:
        return list(csv.DictReader(handle))


#: The twelve House-Lewis tests (initial diameter, length, speed; measured and MSPH results).
TEST_TABLE = {int(row["test"]): {k: float(v) for k, v in row.items() if k != "test"} for row in _read_table("taylor_table1.csv")}
#: Test 7 as reported by the paper, LS-DYNA and the experiment.
TEST7_REFERENCE = {row["quantity"]: row for row in _read_table("taylor_test7_paper.csv")}


def rod_lattice(radius, length, radial_particles):
    """The paper's uniform (R, Z) lattice: particles on the axis and on every surface, equal
    spacing D = radius / (radial_particles - 1) along R and as close to it as fits along Z
    (20 x 191 for test 7). Returns points, ring volumes and the spacings (D_R, D_Z)."""
    if radial_particles < 3:
        raise ValueError(f"radial_particles must be at least 3, got {radial_particles!r}")
    spacing = radius / (radial_particles - 1)
    axial_particles = int(round(length / spacing)) + 1
    r = np.linspace(0.0, radius, radial_particles)
    z = np.linspace(0.0, length, axial_particles)
    points = np.stack(np.meshgrid(r, z, indexing="ij"), axis=-1).reshape(-1, 2)
    spacings = (r[1] - r[0], z[1] - z[0])
    volumes = Axisymmetric().lattice_volumes(points, spacings, [0.0, 0.0], [radius, length])
    return points, volumes, spacings


def build(
    *,
    test: int = 7,
    radial_particles: int = 20,
    smoothing_ratio: float = 1.5,
    a_cs: float = 0.3,
    basis: str = "msph",
    kernel=None,
    material: JohnsonCook | None = None,
    failure_directory=".",
) -> Simulation:
    """The paper's Taylor scene for House-Lewis test ``test`` (1-12)."""
    if test not in TEST_TABLE:
        raise ValueError(f"test must be one of {sorted(TEST_TABLE)}, got {test!r}")
    if basis not in BASES:
        raise ValueError(f"basis must be one of {sorted(BASES)}, got {basis!r}")
    row = TEST_TABLE[test]
    material = material if material is not None else JohnsonCook.low_strength_4340_steel()
    radius, length = 0.5e-3 * row["initial_diameter_mm"], 1e-3 * row["initial_length_mm"]
    points, volumes, spacings = rod_lattice(radius, length, radial_particles)
    n = points.shape[0]
    density = material.eos.reference_density
    velocity = np.zeros((n, 2))
    velocity[:, 1] = -row["impact_speed_m_s"]
    return Simulation(
        initial={
            "position": points,
            "velocity": velocity,
            "mass": density * volumes,
            "density": np.full(n, density),
            "smoothing_length": smoothing_ratio * spacings[0],
            "deviatoric_stress": np.zeros((n, 3, 3)),
            "plastic_strain": np.zeros(n),
            "temperature": np.full(n, material.room_temperature),
            "plastic_work": np.zeros(n),
        },
        geometry=Axisymmetric(),
        basis=BASES[basis](kernel=kernel if kernel is not None else RevisedGaussian()),
        material=material,
        balance=BalanceLaws(energy=False),
        boundaries=[SymmetryAxis(mirror=True), RigidAnvil(axis=1, position=0.0), TractionFree()],
        smoother=ConservativeSmoothing(coefficient=a_cs),
        time_step=CourantTimeStep(number=0.2),
        failure_directory=failure_directory,
    )


class History:
    """Callback recording the paper's time histories (Figs. 2-5) every ``every`` steps."""

    columns = ("time_us", "length_mm", "impact_face_radius_mm", "tail_velocity_m_s", "impact_centre_lift_mm")

    def __init__(self, simulation: Simulation, every: int = 10):
        state = simulation.state
        axis = np.flatnonzero(state.position[:, 0] == 0.0)
        self.tail = int(axis[np.argmax(state.position[axis, 1])])
        self.centre = int(axis[np.argmin(state.position[axis, 1])])
        self.every = every
        self.rows: list[tuple[float, ...]] = []
        self(simulation, force=True)

    def __call__(self, simulation: Simulation, force: bool = False) -> None:
        state = simulation.state
        if not force and state.step % self.every:
            return
        velocity = simulation.integrator.synchronised_velocity(state)
        self.rows.append(
            (
                state.time * 1e6,
                (state.position[:, 1].max() - state.position[:, 1].min()) * 1e3,
                impact_face_radius(state) * 1e3,
                float(velocity[self.tail, 1]),
                state.position[self.centre, 1] * 1e3,
            )
        )

    def array(self) -> np.ndarray:
        return np.asarray(self.rows)


def impact_face_radius(state) -> float:
    """Largest radius among the particles of the impact face (those within half a smoothing
    length of the anvil)."""
    face = state.position[:, 1] <= 0.5 * state.smoothing_length
    return float(state.position[face, 0].max()) if face.any() else 0.0


def undeformed_length(initial_position, position, radius, tolerance=0.002) -> float:
    """Length of the contiguous part of the rod, from the free end, whose mantle has a nominal
    radial strain (R - R_0) / R_0 below ``tolerance`` (0.2 %, the paper's section 5)."""
    mantle = np.flatnonzero(np.isclose(initial_position[:, 0], radius))
    order = mantle[np.argsort(-initial_position[mantle, 1])]  # from the free end down
    strain = position[order, 0] / radius - 1.0
    beyond = np.flatnonzero(np.abs(strain) >= tolerance)
    top = position[order[0], 1]
    if beyond.size == 0:
        return float(top - position[order[-1], 1])
    return float(top - position[order[beyond[0]], 1])


def _above_face(state):
    return state.position[:, 1] > state.smoothing_length / 1.5


def summarise(simulation: Simulation, initial_position, history: History, wall_seconds: float, test: int) -> dict:
    state = simulation.state
    row = TEST_TABLE[test]
    radius = 0.5e-3 * row["initial_diameter_mm"]
    return {
        "test": test,
        "basis": simulation.basis.name,
        "final_length_mm": float(np.ptp(state.position[:, 1]) * 1e3),
        "undeformed_length_mm": undeformed_length(initial_position, state.position, radius) * 1e3,
        "impact_face_diameter_mm": 2e3 * impact_face_radius(state),
        "max_impact_face_radius_mm": float(history.array()[:, 2].max()),
        "max_effective_plastic_strain": float(state.plastic_strain.max()),
        "max_temperature_K": float(state.temperature.max()),
        # The same above the layer of particles on the anvil (more than one spacing up).
        "max_effective_plastic_strain_above_face": float(state.plastic_strain[_above_face(state)].max()),
        "max_temperature_above_face_K": float(state.temperature[_above_face(state)].max()),
        "particles": state.particle_count,
        "steps": state.step,
        "wall_seconds": wall_seconds,
        "end_time_us": state.time * 1e6,
    }


class DeformationFinished:
    """Stop criterion: the plastic work of the whole rod grew by less than ``tolerance`` (relative)
    over the last ``window`` seconds. After the radius stops growing (about 30 us for test 7)
    only elastic vibration and the rebound remain."""

    def __init__(self, window: float = 5e-6, tolerance: float = 1e-3):
        self.window, self.tolerance = window, tolerance
        self.times: list[float] = []
        self.work: list[float] = []

    def __call__(self, simulation: Simulation) -> bool:
        state = simulation.state
        self.times.append(state.time)
        self.work.append(float((state.mass * state.plastic_work).sum()))
        if state.time < 2.0 * self.window or self.work[-1] <= 0.0:
            return False
        earlier = int(np.searchsorted(self.times, state.time - self.window))
        return self.work[-1] - self.work[earlier] <= self.tolerance * self.work[-1]


class Snapshots:
    """Callback keeping positions, plastic strain and temperature at given times."""

    def __init__(self, times_s):
        self.pending = sorted(times_s)
        self.taken: dict[float, dict[str, np.ndarray]] = {}

    def __call__(self, simulation: Simulation) -> None:
        state = simulation.state
        while self.pending and state.time >= self.pending[0] * (1 - 1e-9):
            self.taken[self.pending.pop(0)] = {
                "time": state.time,
                "position": state.position.copy(),
                "plastic_strain": state.plastic_strain.copy(),
                "temperature": state.temperature.copy(),
            }


def energy_account(simulation: Simulation) -> dict[str, float]:
    """Kinetic, elastic (deviatoric and volumetric), plastic work and heat [J] against the
    initial kinetic energy."""
    state = simulation.state
    material = simulation.material
    volume = state.mass / state.density
    deviatoric = (np.einsum("nij,nij->n", state.deviatoric_stress, state.deviatoric_stress) / (4 * material.shear_modulus) * volume).sum()
    volumetric = (state.pressure**2 / (2 * material.eos.bulk_modulus) * volume).sum()
    plastic = float((state.mass * state.plastic_work).sum())
    heat = float((state.mass * material.specific_heat * (state.temperature - material.room_temperature)).sum())
    return {
        "initial_kinetic_J": simulation.initial_totals["kinetic_energy"],
        "kinetic_J": simulation.totals()["kinetic_energy"],
        "elastic_J": float(deviatoric + volumetric),
        "plastic_work_J": plastic,
        "heat_J": heat,
    }


def run(
    *,
    end_time: float | None = None,
    maximum_time: float = 150e-6,
    progress: bool = True,
    history_every: int = 10,
    **scene,
):
    """Build (``scene`` are the keywords of `build`) and run one Taylor test. Without
    ``end_time`` the run stops when the deformation has finished (`DeformationFinished`), at
    ``maximum_time`` at the latest. Returns (simulation, summary, history, snapshots)."""
    import time as clock

    simulation = build(**scene)
    test = scene.get("test", 7)
    initial_position = simulation.state.position.copy()
    history = History(simulation, every=history_every)
    snapshots = Snapshots([15e-6, 30e-6])
    stop = None if end_time is not None else DeformationFinished()
    start = clock.perf_counter()
    simulation.run(end_time if end_time is not None else maximum_time, progress=progress,
                   callbacks=[history, snapshots], stop_when=stop)
    history(simulation, force=True)
    summary = summarise(simulation, initial_position, history, clock.perf_counter() - start, test)
    summary.update(centre_lift(history))
    summary["tail_velocity_drop_us"] = tail_velocity_drop(history)
    summary["energy"] = energy_account(simulation)
    summary["mass_start_kg"] = simulation.initial_totals["mass"]
    summary["mass_end_kg"] = simulation.totals()["mass"]
    summary["particle_steps_per_second"] = summary["particles"] * summary["steps"] / summary["wall_seconds"]
    if 15e-6 in snapshots.taken:
        summary["max_temperature_15us_K"] = float(snapshots.taken[15e-6]["temperature"].max())
        shot = snapshots.taken[15e-6]
        summary["max_temperature_15us_above_face_K"] = float(
            shot["temperature"][shot["position"][:, 1] > simulation.state.smoothing_length.min() / 1.5].max()
        )
    return simulation, summary, history, snapshots


def centre_lift(history: History) -> dict:
    """When and how high the impact-face centre leaves the anvil (Fig. 2)."""
    data = history.array()
    lift = data[:, 4]
    above = np.flatnonzero(lift > 1e-6)
    if above.size == 0:
        return {"impact_centre_max_lift_mm": 0.0, "impact_centre_lift_off_us": None, "impact_centre_recontact_us": None}
    first = above[0]
    after = np.flatnonzero((np.arange(lift.size) > first) & (lift <= 1e-6))
    return {
        "impact_centre_max_lift_mm": float(lift.max()),
        "impact_centre_lift_off_us": float(data[first, 0]),
        "impact_centre_recontact_us": float(data[after[0], 0]) if after.size else None,
    }


def tail_velocity_drop(history: History, fraction: float = 0.01) -> float | None:
    """First time the tail speed falls more than ``fraction`` below its initial value (the
    elastic wave reaching the free end, L / C_e = 6.3 us for test 7)."""
    data = history.array()
    speed = -data[:, 3]
    dropped = np.flatnonzero(speed < (1.0 - fraction) * speed[0])
    return float(data[dropped[0], 0]) if dropped.size else None


def comparison_table(summary: dict) -> str:
    """The run beside the paper, LS-DYNA and the experiment (test 7 reference values)."""
    reference = TEST7_REFERENCE
    rows = [
        ("final length [mm]", summary["final_length_mm"], reference["final_length"]),
        ("max impact-face radius [mm]", summary["max_impact_face_radius_mm"], reference["impact_face_radius_max"]),
        ("impact-face centre max lift [mm]", summary["impact_centre_max_lift_mm"], reference["impact_face_centre_max_lift"]),
        ("impact-face centre re-contact [us]", summary["impact_centre_recontact_us"], reference["impact_face_centre_recontact_time"]),
        ("tail speed starts to drop [us]", summary["tail_velocity_drop_us"], reference["elastic_wave_arrival_at_tail"]),
        ("peak effective plastic strain [-]", summary["max_effective_plastic_strain"], reference["peak_effective_plastic_strain"]),
        ("  the same above the face layer", summary["max_effective_plastic_strain_above_face"], reference["peak_effective_plastic_strain"]),
        ("max temperature [K]", summary["max_temperature_K"], reference["max_temperature_overall"]),
        ("  the same above the face layer", summary["max_temperature_above_face_K"], reference["max_temperature_overall"]),
    ]
    if "max_temperature_15us_K" in summary:
        rows.append(("max temperature at 15 us [K]", summary["max_temperature_15us_K"], reference["max_temperature_15us"]))
    header = f"{'quantity':<36}{'meshfree':>10}{'paper':>10}{'LS-DYNA':>10}{'experiment':>12}"
    lines = [header, "-" * len(header)]
    for name, value, row in rows:
        shown = "-" if value is None else f"{value:.4g}"
        lines.append(f"{name:<36}{shown:>10}{row['msph_paper'] or '-':>10}{row['lsdyna_axisymmetric'] or '-':>10}{row['experiment'] or '-':>12}")
    return "\n".join(lines)


def write_outputs(simulation, summary, history, snapshots, output) -> list:
    """summary.json, history.csv, histories.png (Figs. 2-5) and contours.png (Figs. 6, 8)."""
    import json
    from pathlib import Path

    output = Path(output)
    output.mkdir(parents=True, exist_ok=True)
    paths = []
    path = output / "summary.json"
    path.write_text(json.dumps(summary, indent=2) + "\n")
    paths.append(path)
    path = output / "history.csv"
    with path.open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(History.columns)
        for row in history.rows:
            writer.writerow([f"{value:.8g}" for value in row])
    paths.append(path)
    paths.append(plot_histories(history, output / "histories.png"))
    if snapshots.taken:
        paths.append(plot_contours(snapshots, output / "contours.png"))
    return paths


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_histories(history: History, path):
    plt = _pyplot()
    data = history.array()
    figure, axes = plt.subplots(2, 2, figsize=(10, 7), sharex=True)
    panels = [
        (4, "impact-face centre lift [mm]", "Fig. 2"), (3, "tail axial velocity [m/s]", "Fig. 3"),
        (1, "rod length [mm]", "Fig. 4"), (2, "impact-face radius [mm]", "Fig. 5"),
    ]
    for axis, (column, label, figure_name) in zip(axes.ravel(), panels):
        axis.plot(data[:, 0], data[:, column], lw=1.2)
        axis.set_ylabel(label)
        axis.set_title(f"paper {figure_name}", fontsize=9)
        axis.grid(alpha=0.3)
    for axis in axes[1]:
        axis.set_xlabel("time [us]")
    figure.tight_layout()
    figure.savefig(path, dpi=120)
    plt.close(figure)
    return path


def plot_contours(snapshots: Snapshots, path):
    plt = _pyplot()
    times = sorted(snapshots.taken)
    figure, axes = plt.subplots(2, len(times), figsize=(4.5 * len(times), 8), squeeze=False)
    for column, when in enumerate(times):
        shot = snapshots.taken[when]
        r, z = shot["position"][:, 0] * 1e3, shot["position"][:, 1] * 1e3
        near = z < 12.0
        for row, (name, label) in enumerate((("plastic_strain", "effective plastic strain"), ("temperature", "temperature [K]"))):
            axis = axes[row, column]
            values = shot[name][near]
            # The section: the meridional plane and its mirror image.
            image = axis.tricontourf(np.concatenate([r[near], -r[near]]), np.concatenate([z[near], z[near]]),
                                     np.concatenate([values, values]), levels=14, cmap="inferno")
            figure.colorbar(image, ax=axis, label=label)
            axis.set_aspect("equal")
            axis.set_title(f"t = {shot['time'] * 1e6:.0f} us")
            axis.set_xlabel("R [mm]")
            axis.set_ylabel("Z [mm]")
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)
    return path


def case(parameters: dict) -> dict:
    """One Taylor run as a sweep task: ``parameters`` are keywords of `run` and `build`.
    Returns the summary with the history rows (JSON-serialisable)."""
    parameters = dict(parameters)
    parameters.setdefault("progress", False)
    _, summary, history, _ = run(**parameters)
    summary["history"] = {"columns": list(History.columns), "rows": [list(row) for row in history.rows]}
    return summary
