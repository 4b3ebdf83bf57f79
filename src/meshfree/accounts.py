"""The energy and mass accounts of a run, and the warnings a summary gives when one does not
close.

``energy_error`` is `Simulation.energy_account`'s ``total / initial - 1``: every term the
scene's components report (kinetic, internal or stored elastic, plastic work, the heat of the
stabilisation, contact springs, and what velocity conditions, smoothing and contact resets
remove). In an energy-consistent scheme it is the time-integration error alone. Beyond
``ENERGY_ERROR_LIMIT`` (1 %) in magnitude, an account is not closed: energy is made or lost by
something no term names, and a result that depends on it is suspect. Mass is conserved
exactly by every formulation (each particle keeps its mass), so any relative change beyond
``MASS_ERROR_LIMIT`` (1e-12, round-off of the sum) is reported too. So is a component that
runs on numpy because it gives no compiled kernel (`meshfree.materials.slow_components`), or
keeps a scene off the compiled gas step (`Workspace.slower_path`): its results are right, its
speed is not that of the built-in components.
"""

from __future__ import annotations

from .materials import slow_components

__all__ = ["ENERGY_ERROR_LIMIT", "MASS_ERROR_LIMIT", "accounts", "warnings_of"]

#: Largest magnitude of the energy error that a summary accepts without a warning.
ENERGY_ERROR_LIMIT = 0.01
#: Largest relative change of the total mass that a summary accepts without a warning.
MASS_ERROR_LIMIT = 1e-12


def accounts(simulation) -> dict:
    """``energy`` (every term [J]), ``energy_error``, ``mass_start``, ``mass_end`` [kg] and
    ``mass_error`` (relative) of ``simulation`` now, and the ``warnings`` they call for."""
    energy = simulation.energy_account()
    mass_start, mass_end = simulation.initial_totals["mass"], simulation.totals()["mass"]
    result = {"energy": energy, "energy_error": energy["error"], "mass_start": mass_start, "mass_end": mass_end,
              "mass_error": mass_end / mass_start - 1.0}
    result["warnings"] = warnings_of(result) + [
        f"{text}: it runs on numpy, slower than a compiled component (docs/add-a-material.md)"
        for text in slow_components(simulation.material)]
    slower = simulation.workspace.slower_path
    if slower:
        result["warnings"].append(f"{slower} (docs/architecture.md, \"Components compiled by contract\")")
    return result


def warnings_of(account: dict) -> list[str]:
    """The warnings of an account (module docstring), each a sentence naming the figure and
    the limit."""
    warnings = []
    error = account.get("energy_error")
    if error is not None and not abs(error) <= ENERGY_ERROR_LIMIT:
        warnings.append(f"the energy account does not close: error {100 * error:+.3g} % is beyond "
                        f"+-{100 * ENERGY_ERROR_LIMIT:g} % (meshfree.accounts)")
    mass = account.get("mass_error")
    if mass is not None and not abs(mass) <= MASS_ERROR_LIMIT:
        warnings.append(f"the total mass changed by {mass:+.3g} (relative), beyond {MASS_ERROR_LIMIT:g}")
    return warnings
