"""Benchmark: the oblique impact of test 7's rod, tilted by 10 degrees against the anvil, in
3-D (``examples/scenes/oblique_impact_3d.toml``: half the rod, a plane of symmetry at Y = 0),
to its stop criterion. Prints and writes (``--output``, JSON) the final extent, the face
diameters along and across the plane of the tilt, the rod's bend (the lateral drift of its free
end), the energy account line by line, steps, wall time and particle-steps per second, and
draws the final shape seen along Y with the plastic strain (``--figure``).

    python benchmarks/oblique_impact.py [--particles 19] [--output benchmarks/oblique_impact.json]
                                        [--figure docs/figures/oblique_impact.png]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from meshfree.problems.taylor.solid import run_document, run_figures, scene_document

ROOT = Path(__file__).resolve().parents[1]
SCENE = ROOT / "examples" / "scenes" / "oblique_impact_3d.toml"


def run(particles: int, progress: bool = False) -> dict:
    document = scene_document(SCENE, particles=particles)
    simulation, initial, wall = run_document(document, SCENE.name, progress=progress)
    state = simulation.state
    position = state.position
    low = position[:, 2] < 2e-3  # the footprint: within 2 mm of the anvil
    top = int(np.argmax(initial[:, 2]))
    return {
        **run_figures(state, wall), "height_mm": float(1e3 * position[:, 2].max()),
        "footprint_along_tilt_mm": float(1e3 * np.ptp(position[low, 0])),
        "footprint_across_tilt_mm": float(2e3 * position[low, 1].max()),
        "free_end_drift_x_mm": float(1e3 * (position[top, 0] - initial[top, 0])),
        "largest_plastic_strain": float(state.plastic_strain.max()),
        "energy": simulation.energy_account(),
        "final_position": position, "plastic_strain": np.array(state.plastic_strain), "initial_position": initial,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--particles", type=int, default=19, help="particles across the diameter (default 19)")
    parser.add_argument("--output", type=Path, default=ROOT / "benchmarks" / "oblique_impact.json")
    parser.add_argument("--figure", type=Path, default=ROOT / "docs" / "figures" / "oblique_impact.png")
    arguments = parser.parse_args()
    result = run(arguments.particles, progress=True)
    energy = result["energy"]
    print(f"oblique impact: {result['particles']} particles, {result['steps']} steps to {result['end_time_us']:.1f} us "
          f"in {result['wall_seconds']:.1f} s ({result['particle_steps_per_second']:.3g} particle-steps/s)")
    print(f"  height {result['height_mm']:.3f} mm, footprint {result['footprint_along_tilt_mm']:.3f} mm along the tilt "
          f"x {result['footprint_across_tilt_mm']:.3f} mm across, free end moved {result['free_end_drift_x_mm']:+.3f} mm "
          f"along X, largest plastic strain {result['largest_plastic_strain']:.3f}")
    print("  energy [J]: " + ", ".join(f"{name} {value:.4g}" for name, value in energy.items()))

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure, axes = plt.subplots(figsize=(5, 8))
    initial, position = result["initial_position"], result["final_position"]
    axes.scatter(initial[:, 0] * 1e3, initial[:, 2] * 1e3, s=1, c="0.85", label="at impact")
    shown = axes.scatter(position[:, 0] * 1e3, position[:, 2] * 1e3, s=2, c=result["plastic_strain"], cmap="viridis")
    figure.colorbar(shown, ax=axes, label="effective plastic strain")
    axes.axhline(0.0, color="k")
    axes.set_xlabel("X [mm] (seen along Y)")
    axes.set_ylabel("Z [mm]")
    axes.set_aspect("equal")
    axes.set_title(f"10 degree oblique impact, 181 m/s\nenergy error {100 * energy['error']:+.3f} %")
    axes.legend(loc="upper left", markerscale=6)
    figure.tight_layout()
    figure.savefig(arguments.figure, dpi=120)
    written = {"particles_across_diameter": arguments.particles,
               **{k: v for k, v in result.items() if k not in ("final_position", "plastic_strain", "initial_position")}}
    arguments.output.write_text(json.dumps(written, indent=2) + "\n")
    print(f"wrote {arguments.output} and {arguments.figure}")


if __name__ == "__main__":
    main()
