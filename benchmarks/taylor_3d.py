"""Benchmark: test 7 in 3-D (a quarter rod with two planes of symmetry,
``examples/scenes/taylor_test7_3d.toml``) beside the axisymmetric rod at the same spacing
(``examples/scenes/taylor_test7.toml``), each to its scene's stop criterion. Prints and writes
(``--output``, JSON) L_f, D_f (largest and azimuthal mean, `meshfree.problems.taylor.solid`),
the energy error, steps, wall time and particle-steps per second, and draws the two final
shapes (``--figure``).

    python benchmarks/taylor_3d.py [--particles 10] [--output benchmarks/taylor_3d.json]
                                   [--figure docs/figures/taylor_3d.png]

Compilation is outside the timing: each scene is first run for a few steps.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from meshfree.problems.taylor.solid import run_scene, scene_document
from meshfree.scenes import build_scene

ROOT = Path(__file__).resolve().parents[1]
SCENES = {"3-D quarter rod": "taylor_test7_3d.toml", "axisymmetric": "taylor_test7.toml"}
SHOWN = ("final_length_mm", "impact_face_diameter_mm", "impact_face_diameter_mean_mm", "energy_error", "particles",
         "steps", "wall_seconds", "particle_steps_per_second", "reference_updates")


def _figure(results: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure, (shape, directions) = plt.subplots(1, 2, figsize=(11, 4.5), gridspec_kw={"width_ratios": [2, 1]})
    styles = {"3-D quarter rod": dict(s=0.3, c="tab:blue", alpha=0.3), "axisymmetric": dict(s=5, c="tab:red")}
    for label, result in results.items():
        position = result["final_position"]
        radius = np.hypot(position[:, 0], position[:, 1]) if position.shape[1] == 3 else position[:, 0]
        near = position[:, -1] < 10e-3  # the deformed end
        shape.scatter(position[near, -1] * 1e3, radius[near] * 1e3, label=f"{label} ({result['particles']} particles)",
                      **styles[label])
    shape.set_xlabel("Z [mm]")
    shape.set_ylabel("radius [mm]  (3-D: hypot(X, Y))")
    shape.set_aspect("equal")
    shape.legend(loc="upper right", markerscale=4, fontsize="small")
    shape.set_title("test 7, the deformed end at the stop")
    solid = results["3-D quarter rod"]
    directions.plot(np.arange(0, 91, 10)[: len(solid["impact_face_diameter_by_direction_mm"])],
                    solid["impact_face_diameter_by_direction_mm"], "o-", label="3-D, by direction")
    directions.axhline(results["axisymmetric"]["impact_face_diameter_mm"], color="tab:red", label="axisymmetric")
    directions.axhline(9.5, color="k", linestyle="--", label="experiment 9.5 mm")
    directions.set_xlabel("direction from X [degrees]")
    directions.set_ylabel("impact-face diameter [mm]")
    directions.legend()
    figure.tight_layout()
    figure.savefig(path, dpi=120)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--particles", type=int, default=10, help="particles along the radius (default 10)")
    parser.add_argument("--output", type=Path, default=ROOT / "benchmarks" / "taylor_3d.json")
    parser.add_argument("--figure", type=Path, default=ROOT / "docs" / "figures" / "taylor_3d.png")
    arguments = parser.parse_args()
    results = {}
    for label, file_name in SCENES.items():
        document = scene_document(ROOT / "examples" / "scenes" / file_name, particles=arguments.particles)
        build_scene(document, name=file_name).simulation.run(1.0, max_steps=3, progress=False)  # compile
        results[label] = run_scene(document, file_name)
        print(f"{label}: " + ", ".join(f"{key} {results[label][key]:.6g}" for key in SHOWN))
    solid, axisymmetric = results["3-D quarter rod"], results["axisymmetric"]
    ratios = {key: solid[key] / axisymmetric[key] - 1.0
              for key in ("final_length_mm", "impact_face_diameter_mm", "impact_face_diameter_mean_mm")}
    print("3-D against axisymmetric: " + ", ".join(f"{key} {100 * value:+.2f} %" for key, value in ratios.items()))
    _figure(results, arguments.figure)
    written = {"particles_along_radius": arguments.particles, "relative_to_axisymmetric": ratios,
               **{label: {key: value for key, value in result.items() if not key.endswith("position")}
                  for label, result in results.items()}}
    arguments.output.write_text(json.dumps(written, indent=2) + "\n")
    print(f"wrote {arguments.output} and {arguments.figure}")


if __name__ == "__main__":
    main()
