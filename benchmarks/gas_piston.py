"""Benchmark: the gas piston of ``examples/scenes/gas_piston_1d.toml`` (0.2 m of 4340 steel at
200 m/s into 1.5 m of air at rest, planar 1-D strain, a solid body and a gas body) against the
exact piston problem (`meshfree.problems.gas_piston`). Prints, per spacing, the particles, steps
and wall time, the plateau's pressure (mean, range), density and gas speed against the exact
shock, the shock's position and the energy account's error against the work done on the gas;
draws the pressure profile of the scene's spacing (``--figure``).

    python benchmarks/gas_piston.py [--spacings 10e-3 5e-3 2.5e-3] [--figure docs/figures/gas_piston.png]
                                    [--set formulation.reference_update=0.8]
"""

from __future__ import annotations

import argparse
from pathlib import Path

from meshfree.problems.gas_piston import run

ROOT = Path(__file__).resolve().parents[1]
SCENE = ROOT / "examples" / "scenes" / "gas_piston_1d.toml"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--spacings", type=float, nargs="+", default=[10e-3, 5e-3, 2.5e-3])
    parser.add_argument("--figure", type=Path, default=ROOT / "docs" / "figures" / "gas_piston.png")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help="change one value of the scene (as meshfree run --set); no figure is drawn then")
    arguments = parser.parse_args()
    from meshfree.scenes import parse_override

    overrides = dict(parse_override(text) for text in arguments.set)
    print("| spacing [mm] | particles | steps | wall [s] | plateau P [kPa] (range) | P | rho | gas speed | shock at [m] | "
          "energy error [J] (of the work on the gas) |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    shown = None
    for spacing in arguments.spacings:
        result = run(SCENE, spacing=spacing, overrides=overrides)
        pressure = result["pressure"]
        print(f"| {spacing * 1e3:g} | {result['particles']} | {result['steps']} | {result['wall_seconds']:.2f} | "
              f"{pressure['mean'] / 1e3:.2f} ({pressure['lowest'] / 1e3:.1f}-{pressure['highest'] / 1e3:.1f}) | "
              f"{100 * result['pressure_relative_to_exact']:+.2f} % | {100 * result['density_relative_to_exact']:+.2f} % | "
              f"{100 * result['gas_speed_relative_to_piston']:+.2f} % | {result['shock_position']:.4f} "
              f"({100 * result['shock_position_relative_to_exact']:+.2f} %) | {result['energy_error_joules']:+.1f} "
              f"({result['work_on_gas']:.4g}) |")
        if shown is None or abs(spacing - 5e-3) < abs(shown["spacing"] - 5e-3):
            shown = dict(result, spacing=spacing)
    exact = shown["exact"]
    print(f"exact: shock speed {exact['shock_speed']:.2f} m/s, P {exact['pressure'] / 1e3:.2f} kPa, "
          f"rho {exact['density']:.4f} kg/m^3; shock at {shown['exact_shock_position']:.4f} m; the piston slowed "
          f"from {shown['piston_speed']:.2f} to {shown['final_piston_speed']:.2f} m/s")
    if overrides:
        return

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure, axes = plt.subplots(figsize=(8, 4))
    gas = shown["body"] == 1
    axes.plot(shown["position"][gas], shown["pressure_field"][gas] / 1e3, ".", ms=3, color="tab:blue", label="air")
    axes.axhline(exact["pressure"] / 1e3, color="k", linestyle="--", label="exact plateau")
    axes.axvline(shown["exact_shock_position"], color="0.5", linestyle=":", label="exact shock")
    axes.set_xlim(0.0, 1.5)
    axes.set_xlabel("X [m]")
    axes.set_ylabel("pressure [kPa]")
    axes.set_title(f"steel piston at 200 m/s into air, {shown['spacing'] * 1e3:g} mm spacing, t = 1.5 ms")
    axes.legend(loc="upper right")
    figure.tight_layout()
    arguments.figure.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(arguments.figure, dpi=120)
    print(f"figure: {arguments.figure}")


if __name__ == "__main__":
    main()
