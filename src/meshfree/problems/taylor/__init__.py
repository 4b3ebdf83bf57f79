"""The Taylor impact test: a rod on a rigid anvil, with friction by default (Batra & Zhang
2008, section 4.2, whose anvil is smooth; the House-Lewis tests of its Table 1).

- `scene`: `Rod`, the House-Lewis presets and `build` (any rod, any solid material).
- `analysis`: the measures (by particle identity), the stop criterion, the drift, the energy
  and momentum accounts, and `run`.
- `report`: the text report, the comparison with the paper, the outputs and figures.
"""

from __future__ import annotations

import json

from ...setups import rod_lattice
from .analysis import HISTORY_COLUMNS, RodIdentity, measures, run, undeformed_length
from .report import comparison_table, figures_from, text_report, write_outputs
from .scene import (ANVIL_FRICTION, FORMULATIONS, HOUSE_LEWIS, PRESET_KEYS, PRESET_VALUE, TEST7_REFERENCE, TEST_TABLE, Rod,
                    build, house_lewis, preset_owners, preset_scene)

__all__ = [
    "Rod", "HOUSE_LEWIS", "TEST_TABLE", "TEST7_REFERENCE", "FORMULATIONS", "ANVIL_FRICTION", "build", "house_lewis", "rod_lattice",
    "RodIdentity", "measures", "undeformed_length", "run", "HISTORY_COLUMNS", "comparison_table", "text_report",
    "write_outputs", "figures_from", "case", "preset_scene", "preset_owners", "PRESET_KEYS", "PRESET_VALUE",
]


def case(parameters: dict) -> dict:
    """One Taylor run as a sweep task: ``parameters`` are keywords of `run` and `build`
    (a material file path under ``material_file``, or a material file's ``[material]`` table
    under ``material``). Returns the summary with the history rows
    (JSON-serialisable).

    With ``checkpoint_directory`` and ``checkpoint_every`` among the parameters the run writes
    checkpoints there and, if that directory already holds one of the same parameters (a run
    interrupted with its sweep), continues from the newest good one."""
    parameters = dict(parameters)
    checkpoint_directory = parameters.pop("checkpoint_directory", None)
    checkpoint_every = parameters.pop("checkpoint_every", None)
    scene = json.loads(json.dumps(parameters, sort_keys=True))  # what the checkpoints are checked against
    if checkpoint_directory is not None:
        from ... import checkpoints

        parameters.update(checkpoint_directory=checkpoint_directory, checkpoint_every=checkpoint_every,
                          checkpoint_scene=scene)
        if checkpoints.checkpoint_files(checkpoint_directory):
            parameters["restart"] = checkpoints.latest(checkpoint_directory, scene=scene)
    parameters.setdefault("progress", False)
    material_file = parameters.pop("material_file", None)
    if material_file is not None:
        from ...material_files import load_material

        parameters["material"] = load_material(material_file)
    if isinstance(parameters.get("material"), dict):  # a material file's [material] table
        from ...material_files import material_from_table

        parameters["material"] = material_from_table(parameters["material"])
    rod = parameters.pop("rod", None)
    if isinstance(rod, dict):
        parameters["rod"] = Rod(**rod)
    _, summary, history, _ = run(**parameters)
    summary["history"] = {"columns": list(HISTORY_COLUMNS), "rows": [list(row) for row in history.rows]}
    return summary
