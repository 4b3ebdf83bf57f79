"""Tasks for the sweep tests, importable by dask worker processes."""

from __future__ import annotations

import os
import time
from pathlib import Path


def square(parameters: dict) -> dict:
    """Record the call in ``parameters['log']`` (one file per call) and return x**2."""
    log = Path(parameters["log"])
    log.mkdir(parents=True, exist_ok=True)
    (log / f"{parameters['x']}-{os.getpid()}-{time.time_ns()}").touch()
    if parameters["x"] == parameters.get("fail_at"):
        raise ValueError(f"x = {parameters['x']} is the failing run")
    return {"square": parameters["x"] ** 2}


def slow_square(parameters: dict) -> dict:
    """square(); every run but x = 0 first waits while the file ``parameters['hold']`` exists."""
    while parameters["x"] != 0 and Path(parameters["hold"]).exists():
        time.sleep(0.1)
    return square(parameters)
