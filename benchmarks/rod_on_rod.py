"""Benchmark: the symmetric rod-on-rod test (``examples/scenes/rod_on_rod_3d.toml``: two test-7
rods at +-181 m/s, a frictionless Hertz contact between them) beside one such rod on a smooth
rigid anvil (``examples/scenes/taylor_test7_3d.toml`` with ``friction = 0``) at the same spacing,
in 3-D, each to its stop criterion. By symmetry the interface does not move, so the two must
give the same L_f. Prints and writes (``--output``, JSON) L_f and D_f of each rod, the
interface's drift, momentum, the energy account, steps, wall time and particle-steps per
second, and draws the final shapes (``--figure``).

    python benchmarks/rod_on_rod.py [--particles 8] [--output benchmarks/rod_on_rod.json]
                                    [--figure docs/figures/rod_on_rod.png]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from meshfree.problems.taylor.solid import run_rod_on_rod, run_scene, scene_document

ROOT = Path(__file__).resolve().parents[1]
SCENES = ROOT / "examples" / "scenes"


def rod_on_rod(particles: int, progress: bool = False) -> dict:
    """The two rods, ``particles`` along a radius (2 particles - 1 across the diameter)."""
    document = scene_document(SCENES / "rod_on_rod_3d.toml", particles=2 * particles - 1)
    return run_rod_on_rod(document, "rod_on_rod_3d.toml", progress=progress)


def rod_on_anvil(particles: int, progress: bool = False) -> dict:
    document = scene_document(SCENES / "taylor_test7_3d.toml", particles=particles)
    document["boundaries"][2]["friction"] = 0.0
    return run_scene(document, "taylor_test7_3d.toml", progress=progress)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--particles", type=int, default=8, help="particles along the radius (default 8)")
    parser.add_argument("--output", type=Path, default=ROOT / "benchmarks" / "rod_on_rod.json")
    parser.add_argument("--figure", type=Path, default=ROOT / "docs" / "figures" / "rod_on_rod.png")
    arguments = parser.parse_args()
    pair = rod_on_rod(arguments.particles, progress=True)
    anvil = rod_on_anvil(arguments.particles, progress=True)
    upper = pair["upper rod"]["final_length_mm"]
    relative = upper / anvil["final_length_mm"] - 1.0
    energy = pair["energy"]
    print(f"rod on rod: {pair['particles']} particles, {pair['steps']} steps in {pair['wall_seconds']:.1f} s "
          f"({pair['particle_steps_per_second']:.3g} particle-steps/s); L_f {upper:.3f} and "
          f"{pair['lower rod']['final_length_mm']:.3f} mm, D_f {pair['upper rod']['impact_face_diameter_mm']:.3f} mm; "
          f"interface drift {pair['interface_drift_mm']:.2e} mm; momentum {pair['momentum_z']:.2e} of "
          f"{pair['momentum_scale']:.3g} kg m/s; energy error {100 * energy['error']:+.3f} %, contact energy "
          f"{energy.get('body contact', 0.0):.3g} J")
    print(f"rod on a smooth anvil: L_f {anvil['final_length_mm']:.3f} mm, D_f {anvil['impact_face_diameter_mm']:.3f} mm, "
          f"{anvil['steps']} steps in {anvil['wall_seconds']:.1f} s; rod on rod against it: L_f {100 * relative:+.2f} %")

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure, axes = plt.subplots(figsize=(9, 4.5))
    position = pair["final_position"]
    radius = np.hypot(position[:, 0], position[:, 1])
    axes.scatter(position[:, 2] * 1e3, radius * 1e3, s=1, c=np.where(pair["body"] == 0, "tab:blue", "tab:green"),
                 label="rod on rod (two bodies)")
    solid = anvil["final_position"]
    axes.scatter(solid[:, 2] * 1e3, np.hypot(solid[:, 0], solid[:, 1]) * 1e3, s=1, c="tab:red", alpha=0.4,
                 label="one rod on a smooth rigid anvil")
    axes.set_xlabel("Z [mm]")
    axes.set_ylabel("radius hypot(X, Y) [mm]")
    axes.set_xlim(-12.0, 12.0)
    axes.set_ylim(0.0, 7.0)
    axes.set_aspect("equal")
    axes.legend(loc="upper left", markerscale=6, fontsize="small")
    axes.set_title(f"rod on rod at +-181 m/s (the impact ends): L_f {upper:.2f} mm, on a smooth anvil "
                   f"{anvil['final_length_mm']:.2f} mm", fontsize="medium")
    figure.tight_layout()
    figure.savefig(arguments.figure, dpi=120)
    written = {"particles_along_radius": arguments.particles, "final_length_relative_to_anvil": relative,
               "rod_on_rod": {k: v for k, v in pair.items() if k not in ("final_position", "body")},
               "rod_on_anvil": {k: v for k, v in anvil.items() if not k.endswith("position")}}
    arguments.output.write_text(json.dumps(written, indent=2) + "\n")
    print(f"wrote {arguments.output} and {arguments.figure}")


if __name__ == "__main__":
    main()
