"""One run over several processes: the body cut into parts by recursive coordinate bisection
(`partition`), each process stepping its part with a halo of its neighbours' particles
(`halo`, `solid`), over MPI (`communicator`; ``pip install 'meshfree[mpi]'``). `DistributedRun`
runs a variational solid so; docs/parallel.md says how, and what it measured.

The names below are loaded when first used, so that a program that only asks `world` how
many processes it runs on (every `meshfree` command) loads neither scipy's sparse matrices
nor the run's loops."""

from .communicator import CommunicationFailed, Communicator, MPICommunicator, SingleProcess, world

__all__ = ["CommunicationFailed", "Communicator", "MPICommunicator", "SingleProcess", "world", "recursive_bisection",
           "DistributedRun", "PartOfBody", "admission_problems", "LoadBalance"]

_LAZY = {"recursive_bisection": "partition", "LoadBalance": "partition", "DistributedRun": "run",
         "PartOfBody": "run", "admission_problems": "run"}


def __getattr__(name):
    if name in _LAZY:
        from importlib import import_module

        return getattr(import_module(f"{__name__}.{_LAZY[name]}"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
