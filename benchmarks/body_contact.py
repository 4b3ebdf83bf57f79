"""Benchmark: the cost of the contact between bodies on the rod-on-rod scene
(``examples/scenes/rod_on_rod_3d.toml``), with the contact's search restricted to the
particles near another body's box (`meshfree.contacts.BodyContact`, today) and with a search
of every particle (the contact before, as a subclass here), in one process, windows of steps
alternated so that both see the same machine. Prints the wall time per step of each window,
the contact's own share, their ratio, and how far the two runs' positions end apart (the
pairs are summed in another order, so round-off only).

    python benchmarks/body_contact.py [--particles 8] [--steps 100] [--repeats 4]
"""

from __future__ import annotations

import argparse
import contextlib
import time
from pathlib import Path

import numpy as np

from meshfree.contacts import BodyContact
from meshfree.neighbors import find_neighbors
from meshfree.problems.taylor.solid import scene_document
from meshfree.scenes import build_scene

ROOT = Path(__file__).resolve().parents[1]


def _whole_search(self, state):
    """The contact's search as it was: every particle, every step."""
    return find_neighbors(state.position, 2.0 * float(state.contact_radius.max()) * (1.0 + 1e-12))


@contextlib.contextmanager
def searching(whole: bool):
    """`BodyContact` searching every particle (``whole``) or today's way, for the block."""
    today = BodyContact._pairs
    if whole:
        BodyContact._pairs = _whole_search
    try:
        yield
    finally:
        BodyContact._pairs = today


def scene(particles: int):
    document = scene_document(ROOT / "examples" / "scenes" / "rod_on_rod_3d.toml", particles=2 * particles - 1,
                              end_time=1.0)
    return build_scene(document, name="rod_on_rod_3d.toml").simulation


def contact_seconds(simulation, calls: int = 20) -> float:
    """The contact's add_acceleration alone on the current state, per call."""
    contact = next(b for b in simulation.boundaries if isinstance(b, BodyContact))
    scratch = np.zeros_like(simulation.state.velocity)
    start = time.perf_counter()
    for _ in range(calls):
        contact.add_acceleration(simulation.state, scratch)
    return (time.perf_counter() - start) / calls


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--particles", type=int, default=8, help="particles along the radius (default 8)")
    parser.add_argument("--steps", type=int, default=100, help="steps per window (default 100)")
    parser.add_argument("--repeats", type=int, default=4, help="windows of each (default 4)")
    arguments = parser.parse_args()
    runs = {"near bodies (today)": scene(arguments.particles), "every particle (before)": scene(arguments.particles)}
    whole = {"near bodies (today)": False, "every particle (before)": True}
    for name, simulation in runs.items():
        with searching(whole[name]):
            simulation.run(1.0, max_steps=20, progress=False)  # compiles
    print(f"rod on rod, {next(iter(runs.values())).state.particle_count} particles; {arguments.steps} steps a window")
    ratios = []
    for repeat in range(arguments.repeats):
        times = {}
        for name, simulation in runs.items():
            with searching(whole[name]):
                start = time.perf_counter()
                simulation.run(1.0, max_steps=arguments.steps, progress=False)  # steps more
                step = (time.perf_counter() - start) / arguments.steps
                contact = contact_seconds(simulation)
            times[name] = step
            print(f"  window {repeat + 1}, {name}: {1e3 * step:.2f} ms a step, of which the contact "
                  f"{1e3 * contact:.3f} ms (step {simulation.state.step})")
        ratios.append(times["near bodies (today)"] / times["every particle (before)"])
    today, before = runs.values()
    apart = float(np.abs(today.state.position - before.state.position).max())
    print(f"step time today / before: {', '.join(f'{ratio:.3f}' for ratio in ratios)}; positions end "
          f"{apart:.2e} m apart after {today.state.step} steps")


if __name__ == "__main__":
    main()
