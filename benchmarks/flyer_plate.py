"""Benchmark: the flyer plate of ``examples/scenes/flyer_plate_1d.toml`` (4 mm of copper at
800 m/s onto 12 mm of 4340 steel, planar 1-D strain, two bodies of two materials) against the
impedance-match solution of its two materials (`meshfree.problems.flyer_plate`). Prints and
writes (``--output``, JSON) the stress plateau of the transmitted shock (mean, range) and the
target's particle speed against the match, with the hydrodynamic match beside it, the energy
error, steps and wall time; draws the stress profile (``--figure``). ``--spacing`` refines
both plates.

    python benchmarks/flyer_plate.py [--spacing 0.05e-3] [--output benchmarks/flyer_plate.json]
                                     [--figure docs/figures/flyer_plate.png]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from meshfree.problems.flyer_plate import WINDOW, run

ROOT = Path(__file__).resolve().parents[1]
SCENE = ROOT / "examples" / "scenes" / "flyer_plate_1d.toml"
def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--spacing", type=float, default=None, help="particle spacing [m] (default the scene's)")
    parser.add_argument("--output", type=Path, default=ROOT / "benchmarks" / "flyer_plate.json")
    parser.add_argument("--figure", type=Path, default=ROOT / "docs" / "figures" / "flyer_plate.png")
    arguments = parser.parse_args()
    result = run(SCENE, spacing=arguments.spacing)
    match, measured = result["match"], result["plateau"]
    print(f"flyer plate: {result['particles']} particles, {result['steps']} steps in {result['wall_seconds']:.2f} s, "
          f"energy error {100 * result['energy_error']:+.3f} %")
    print(f"  plateau {measured['mean'] / 1e9:.3f} GPa (range {measured['lowest'] / 1e9:.3f}-{measured['highest'] / 1e9:.3f} "
          f"over {measured['particles']} particles) against the impedance match {match['stress'] / 1e9:.3f} GPa: "
          f"{100 * result['plateau_relative_to_match']:+.2f} %; hydrodynamic match "
          f"{result['hydrodynamic_match']['stress'] / 1e9:.3f} GPa")
    print(f"  particle speed {result['particle_speed']:.1f} m/s against {match['particle_speed']:.1f} m/s: "
          f"{100 * result['particle_speed_relative_to_match']:+.2f} %")

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure, axes = plt.subplots(figsize=(8, 4))
    for body, colour, label in ((0, "tab:orange", "copper flyer"), (1, "tab:blue", "steel target")):
        chosen = result["body"] == body
        axes.plot(result["position"][chosen] * 1e3, result["stress"][chosen] / 1e9, ".", ms=3, color=colour, label=label)
    axes.axhline(match["stress"] / 1e9, color="k", linestyle="--", label="impedance match")
    axes.axhline(result["hydrodynamic_match"]["stress"] / 1e9, color="0.5", linestyle=":", label="hydrodynamic match")
    axes.axvspan(WINDOW[0] * 1e3, WINDOW[1] * 1e3, color="0.9", label="measured plateau")
    axes.set_xlabel("X [mm]")
    axes.set_ylabel("compressive stress -sigma_XX [GPa]")
    axes.legend()
    axes.set_title(f"copper at {result['impact_speed']:.0f} m/s on 4340 steel, t = 1.2 us")
    figure.tight_layout()
    figure.savefig(arguments.figure, dpi=120)
    written = {k: v for k, v in result.items() if k not in ("position", "stress", "body")}
    arguments.output.write_text(json.dumps(written, indent=2) + "\n")
    print(f"wrote {arguments.output} and {arguments.figure}")


if __name__ == "__main__":
    main()
