"""How long numba spends compiling, so that a first run can say so.

numba compiles a loop the first time it is called with new argument types, and caches it on
disk (``cache=True``, and `meshfree.specialise` for the loops specialised per combination of
components); later processes load it from the cache, which fires no compilation.
`CompilationMeter` listens to numba's ``numba:compile`` events and counts the outermost
compilations and their wall time; with ``announce`` it writes one line to stderr when the
first one starts, so that a user knows why the first run on a machine waits.
"""

from __future__ import annotations

import sys
import time

from numba.core import event

__all__ = ["CompilationMeter"]


class CompilationMeter(event.Listener):
    """Use as a context manager: ``functions`` and ``seconds`` of the outermost compilations
    inside it (a compiled function that compiles its callees counts once), and ``compiled``,
    (seconds, function name) of each."""

    def __init__(self, announce: str | None = None, stream=None):
        super().__init__()
        self.functions = 0
        self.seconds = 0.0
        self.compiled: list[tuple[float, str]] = []
        self._depth = 0
        self._started = 0.0
        self._announce = announce
        self._stream = stream if stream is not None else sys.stderr

    def on_start(self, event_):
        if self._depth == 0:
            self._started = time.perf_counter()
            self._name = getattr(getattr(event_.data.get("dispatcher"), "py_func", None), "__qualname__", "?")
            if self._announce and self.functions == 0:
                print(self._announce, file=self._stream, flush=True)
        self._depth += 1

    def on_end(self, event_):
        self._depth -= 1
        if self._depth == 0:
            seconds = time.perf_counter() - self._started
            self.seconds += seconds
            self.functions += 1
            self.compiled.append((seconds, self._name))

    def __enter__(self):
        event.register("numba:compile", self)
        return self

    def __exit__(self, *exc):
        event.unregister("numba:compile", self)
        return False

    def report(self) -> str:
        """One line on what was compiled (empty where nothing was)."""
        if not self.functions:
            return ""
        return (f"compiled {self.functions} function{'s' if self.functions != 1 else ''} in {self.seconds:.1f} s (numba; cached for the next run, "
                f"`meshfree compile` fills the cache ahead)")
