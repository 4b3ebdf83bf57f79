"""Model: how a run over P processes (`meshfree.parallel`) would scale, from the halo of each
partition and the costs that `benchmarks/parallel.py` measured on this machine.

The halo is counted, not assumed: for each P the body's cubic lattice (test 7's rod in 3-D,
a quarter rod on two planes of symmetry or the whole rod) is cut by the recursive bisection,
and each part's layers are found on the lattice's neighbour graph (`meshfree.parallel.halo`;
the reference pairs of the scene, without the images across the planes). One step on P
processes then costs, on the busiest process,

    t_rows * (own + layer 1)             the rows it sums (its own and layer 1's, `halo`)
  + t_value * (numbers it sends)         the halo exchange, at the measured cost per number
  + t_latency * (neighbours + 5 log2 P)  one message per neighbour and 5 reductions
  + (t_replicated + t_divided / P) / steps_per_update
                                         the reference update: the part made on the whole
                                         body by every process, and the part divided among
                                         them (the blocks of the pairs, the parts' rows)
  + 8 N w / (bandwidth steps_per_update) the gather of the whole body at each update

with t_rows, t_value and the update measured (``--measured``, the JSON of
`benchmarks/parallel.py`), and t_latency and the bandwidth assumed (``--latency``,
``--bandwidth``: an InfiniBand cluster by default). The update's two parts are found from
its time on one process (t_replicated + t_divided) and on each of two (t_replicated +
t_divided / 2), each the least of the runs; the model assumes the update takes that form,
its communication included. Prints the efficiency T_1 / (P T_P) and the halo for each P, and
draws them (``--figure``), beside the efficiency with the whole update divided by P (an upper
bound).

    python benchmarks/parallel_model.py [--measured benchmarks/parallel.json] [--figure docs/figures/parallel_model.png]
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import numpy as np

from meshfree.kernels import RevisedGaussian
from meshfree.neighbors import find_neighbors
from meshfree.parallel import recursive_bisection
from meshfree.parallel.halo import PairJoins, all_halos

ROOT = Path(__file__).resolve().parents[1]
RADIUS, LENGTH = 3.7975e-3, 37.97e-3


def rod_lattice(particles: int, quarter: bool) -> tuple[np.ndarray, float]:
    """The cubic lattice of test 7's rod (spacing radius / (particles - 1)), a quarter or whole."""
    spacing = RADIUS / (particles - 1)
    across = np.arange(0.0 if quarter else -RADIUS, RADIUS + 0.5 * spacing, spacing)
    along = np.arange(0.0, LENGTH + 0.5 * spacing, spacing)
    points = np.stack(np.meshgrid(across, across, along, indexing="ij"), axis=-1).reshape(-1, 3)
    inside = points[:, 0] ** 2 + points[:, 1] ** 2 <= (RADIUS + 1e-9) ** 2
    return points[inside], spacing


def lattice_joins(points, spacing, smoothing_ratio=1.5):
    """The joins of the lattice's neighbour pairs (`PairJoins`): one support for every point,
    so the pairs are symmetric and each row is its own transposed row."""
    found = find_neighbors(points, RevisedGaussian().support * smoothing_ratio * spacing)
    bounds = np.stack([found.offsets[:-1], found.offsets[1:]], axis=1).astype(np.uint64)
    return PairJoins(bounds, found.indices, bounds, found.indices)


def halo_table(points, joins, processes, width):
    table = []
    for parts in processes:
        owner = recursive_bisection(points, parts)
        halos = all_halos(joins, owner, parts)
        rows = [halo.full_rows for halo in halos]
        busiest = int(np.argmax(rows))
        table.append({"processes": parts, "particles_per_process": points.shape[0] / parts,
                      "rows_busiest": rows[busiest], "halo_busiest": halos[busiest].halo_count,
                      "neighbours_busiest": len(halos[busiest].send),
                      "values_sent_busiest": int(sum(r.size for r in halos[busiest].send.values())) * width})
    return table


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--measured", type=Path, default=ROOT / "benchmarks" / "parallel.json")
    parser.add_argument("--latency", type=float, default=2e-6, help="seconds per message (default 2 us)")
    parser.add_argument("--bandwidth", type=float, default=10e9, help="bytes per second (default 10 GB/s)")
    parser.add_argument("--processes", default="1,2,4,8,16,32,64,128,256,512,1024")
    parser.add_argument("--output", type=Path)
    parser.add_argument("--figure", type=Path)
    arguments = parser.parse_args()
    measured = json.loads(arguments.measured.read_text())
    serial = measured["runs"]["one process, 1 thread"]
    parallel = measured["runs"][f"{measured['ranks']} processes, 1 thread each"]
    particles, steps = serial[0]["particles"], serial[0]["steps"]
    t_update_total = min(run["update_seconds_whole"] for run in serial)
    updates = parallel[0]["partitions"] - 1
    t_rows = (min(run["wall_seconds"] for run in serial) - t_update_total) / (steps * particles)
    values = max(parallel[0]["values_sent_per_step"])
    t_value = min(max(run["exchange_seconds"]) for run in parallel) / (steps * values)
    # The numbers per particle sent (every field of the state): on 2 processes, process 0 sends
    # process 1 all of process 1's halo.
    width = parallel[0]["values_sent_per_step"][0] // parallel[0]["halo"][1]
    # The update on one process and on the busiest of two: its replicated and divided parts.
    t_update_two = min(max(run["update_seconds"]) for run in parallel)
    divided = min(max(2.0 * (t_update_total - t_update_two), 0.0), t_update_total)
    t_update_per_particle = t_update_total / (updates * particles)
    t_replicated_per_particle = (t_update_total - divided) / (updates * particles)
    t_divided_per_particle = divided / (updates * particles)
    processes = [int(p) for p in arguments.processes.split(",")]
    rods = {"quarter rod, 10 radial (measured: benchmarks/parallel.json)": (10, True),
            "quarter rod, 14 radial (measured: benchmarks/parallel_14.json)": (14, True),
            "quarter rod, 20 radial (57 682 in the scene)": (20, True),
            "whole rod, 20 radial (the paper's spacing)": (20, False)}
    report = {"measured_on": str(arguments.measured.name), "t_rows_s": t_rows, "t_value_s": t_value,
              "t_update_per_particle_s": t_update_per_particle,
              "t_update_replicated_per_particle_s": t_replicated_per_particle,
              "t_update_divided_per_particle_s": t_divided_per_particle, "steps_per_update": steps / updates,
              "latency_s": arguments.latency, "bandwidth_B_s": arguments.bandwidth, "rods": {}}
    for name, (radial, quarter) in rods.items():
        points, spacing = rod_lattice(radial, quarter)
        joins = lattice_joins(points, spacing)
        n = points.shape[0]
        measured_only = radial < 20  # the rods measured here: 1 and 2 processes, to set the model beside them
        table = halo_table(points, joins, [p for p in processes if n / p >= 8 and (p <= 2 or not measured_only)],
                           width)
        one = t_rows * n + t_update_per_particle * n / (steps / updates)
        for row in table:
            p = row["processes"]
            step = (t_rows * row["rows_busiest"] + t_value * row["values_sent_busiest"]
                    + arguments.latency * (row["neighbours_busiest"] + 5 * math.ceil(math.log2(p)) if p > 1 else 0)
                    + (t_replicated_per_particle * n + t_divided_per_particle * n / p
                       + (8 * n * width / arguments.bandwidth if p > 1 else 0.0)) / (steps / updates))
            row["modelled_step_s"] = step
            row["efficiency"] = one / (p * step)
            row["efficiency_without_replicated_update"] = one / (p * (step - t_replicated_per_particle * n
                                                                  * (1.0 - 1.0 / p) / (steps / updates)))
        report["rods"][name] = {"particles": n, "table": table}
        print(f"{name}: {n} particles")
        for row in table:
            print(f"  P = {row['processes']:5d}: {row['particles_per_process']:9.0f} per process, halo "
                  f"{row['halo_busiest']:6d}, sends {row['values_sent_busiest'] * 8 / 1e6:7.3f} MB/step, "
                  f"efficiency {row['efficiency']:.3f} ({row['efficiency_without_replicated_update']:.3f} with the "
                  f"update divided too)")
    if arguments.output is not None:
        arguments.output.write_text(json.dumps(report, indent=2) + "\n")
    if arguments.figure is not None:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        figure, axis = plt.subplots(figsize=(6.4, 4.2))
        modelled = {name: rod for name, rod in report["rods"].items() if "20 radial" in name}
        for (name, rod), colour in zip(modelled.items(), ("C0", "C1")):
            p = [row["processes"] for row in rod["table"]]
            axis.semilogx(p, [row["efficiency"] for row in rod["table"]], "o-", color=colour, base=2,
                          label=f"{name}: as built")
            axis.semilogx(p, [row["efficiency_without_replicated_update"] for row in rod["table"]], "s--",
                          color=colour, base=2, label="  with the reference update divided too")
        measured_efficiency = measured["strong_scaling_efficiency"]
        axis.plot([measured["ranks"]] * len(measured_efficiency), measured_efficiency, "k*", markersize=10,
                  label=f"measured here ({measured['particles_per_radius']} radial quarter rod)")
        axis.set_xlabel("processes")
        axis.set_ylabel("strong-scaling efficiency T1 / (P TP)")
        axis.set_ylim(0.0, 1.05)
        axis.grid(True, alpha=0.3)
        axis.legend(fontsize=7)
        figure.tight_layout()
        figure.savefig(arguments.figure, dpi=150)


if __name__ == "__main__":
    main()
