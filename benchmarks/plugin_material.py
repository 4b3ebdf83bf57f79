"""Benchmark: a plugin material's time per step against the built-in Johnson-Cook's.

Test 7's rod (20 radial particles, ``--radial-particles``) at its default settings, four
ways, measured side by side in one process, alternating, ``--repeats`` times:

- ``johnson_cook_steel``: the paper's 4340 steel (built-in);
- ``johnson_cook_copper``: OFHC copper with Johnson-Cook's constants (built-in law, the
  material file ``examples/materials/copper_ofhc_johnson_cook.toml``). A copper rod deforms
  more than the steel one and so updates its reference configuration more often; this is
  the like-for-like comparison for the plugin's copper;
- ``zerilli_armstrong``: the OFHC copper of the ``meshfree-zerilli-armstrong`` plugin,
  whose flow stress meshfree compiles from its scalar kernel into the return map;
- ``zerilli_armstrong_general``: the same material on the general path (the EOS's numpy
  methods, the trial-stress, flow-stress and return loops one after another), the route a
  plugin material took before materials were compiled by their kernels.

Each run first takes ``--warm-up`` steps (compilation and the impact's first contact), then
``--steps`` timed steps. Prints the median seconds per step and particle-steps per second
of each, and their ratios to Johnson-Cook; writes them to ``--output`` as JSON.

    python benchmarks/plugin_material.py [--steps 1500] [--repeats 3] [--output benchmarks/plugin_material.json]
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from pathlib import Path

from attrs import frozen

from meshfree.material_files import load_material
from meshfree.materials import JohnsonCook
from meshfree.problems import taylor

ROOT = Path(__file__).resolve().parents[1]


def _materials():
    from meshfree_zerilli_armstrong import ZerilliArmstrongFCC

    @frozen(kw_only=True)
    class GeneralPath(ZerilliArmstrongFCC):
        def update_strength(self, state, kinematics, dt):
            self.update_strength_general(state, kinematics, dt)

    copper = ZerilliArmstrongFCC.ofhc_copper()
    general = GeneralPath(**{attribute.name: getattr(copper, attribute.name) for attribute in copper.__attrs_attrs__})
    return {"johnson_cook_steel": JohnsonCook.low_strength_4340_steel(),
            "johnson_cook_copper": load_material(ROOT / "examples" / "materials" / "copper_ofhc_johnson_cook.toml"),
            "zerilli_armstrong": copper, "zerilli_armstrong_general": general}


def seconds_per_step(material, *, radial_particles: int, warm_up: int, steps: int) -> tuple[float, int, int]:
    """(wall seconds per step over ``steps`` steps after ``warm_up`` ones, particles,
    reference updates in the timed steps)."""
    simulation = taylor.build(material=material, radial_particles=radial_particles)
    simulation.run(1.0, max_steps=warm_up, progress=False)
    updates = len(simulation.workspace.reference_updates)
    start = time.perf_counter()
    simulation.run(1.0, max_steps=warm_up + steps, progress=False)
    seconds = (time.perf_counter() - start) / steps
    return seconds, simulation.state.particle_count, len(simulation.workspace.reference_updates) - updates


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--radial-particles", type=int, default=20)
    parser.add_argument("--warm-up", type=int, default=300)
    parser.add_argument("--steps", type=int, default=1500)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--output", type=Path, default=ROOT / "benchmarks" / "plugin_material.json")
    arguments = parser.parse_args()
    materials = _materials()
    timings = {name: [] for name in materials}
    updates = {}
    particles = 0
    for _ in range(arguments.repeats):
        for name, material in materials.items():
            seconds, particles, updates[name] = seconds_per_step(
                material, radial_particles=arguments.radial_particles, warm_up=arguments.warm_up, steps=arguments.steps)
            timings[name].append(seconds)
    steel, copper = (statistics.median(timings[name]) for name in ("johnson_cook_steel", "johnson_cook_copper"))
    results = []
    print(f"test 7's rod, {particles} particles, {arguments.steps} steps after {arguments.warm_up}, "
          f"median of {arguments.repeats}\n")
    print("| material | ms per step | particle-steps/s | reference updates | ratio to JC copper | ratio to JC steel |\n"
          + "| --- " * 6 + "|")
    for name, values in timings.items():
        median = statistics.median(values)
        print(f"| {name} | {1e3 * median:.3f} | {particles / median:.3g} | {updates[name]} | {median / copper:.3f} | "
              f"{median / steel:.3f} |")
        results.append({"material": name, "seconds_per_step": values, "median_seconds_per_step": median,
                        "particle_steps_per_second": particles / median, "reference_updates": updates[name],
                        "ratio_to_johnson_cook_copper": median / copper, "ratio_to_johnson_cook_steel": median / steel})
    arguments.output.write_text(json.dumps({"particles": particles, "steps": arguments.steps,
                                            "warm_up": arguments.warm_up, "results": results}, indent=2) + "\n")


if __name__ == "__main__":
    main()
