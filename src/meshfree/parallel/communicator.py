"""The processes of one run and what they say to each other: the reductions, gathers and halo
exchanges of `meshfree.parallel`, over MPI (mpi4py, the optional extra ``meshfree[mpi]``) or
within one process.
"""

from __future__ import annotations

import abc
import functools
import math
import os
import time

import numpy as np

__all__ = ["Communicator", "SingleProcess", "MPICommunicator", "CommunicationFailed", "world"]


class CommunicationFailed(RuntimeError):
    """A reduction, gather or exchange between the processes of a run failed. Most often another
    process has died (killed, or out of memory) and this one learnt it before the launcher
    ended the job; the message names the call, the processes it involved and MPI's own words."""


class Communicator(abc.ABC):
    """What the processes of a run exchange. ``rank`` is this process's number, ``size`` the
    number of processes; every call is collective (each process makes it, in the same order)
    except `exchange`, which only neighbours share."""

    rank: int = 0
    size: int = 1
    #: The processes of this run on this machine (they share its cores).
    machine_size: int = 1
    #: Wall time [s] spent in this communicator's calls so far: sending, receiving, and
    #: waiting for the other processes to arrive (what a process's own work is measured
    #: without, `meshfree.parallel.run.DistributedRun.computing_seconds`).
    seconds: float = 0.0

    @abc.abstractmethod
    def least(self, value: float) -> float:
        """The least ``value`` over the processes."""

    @abc.abstractmethod
    def any(self, flag) -> bool:
        """Whether ``flag`` is true on any process."""

    @abc.abstractmethod
    def total(self, value):
        """The sum over the processes of ``value`` (a number or an array), added in rank order,
        so that every process has the same sum to the last bit."""

    @abc.abstractmethod
    def gather_rows(self, rows: np.ndarray) -> np.ndarray:
        """Every process's ``rows`` (float64, (n_q, k), the same k), stacked in rank order, on
        every process."""

    @abc.abstractmethod
    def gather_columns(self, columns: np.ndarray) -> np.ndarray:
        """Every process's ``columns`` (an array (..., n_q) of the same dtype and leading shape
        on each), joined along the last axis in rank order, on every process."""

    @abc.abstractmethod
    def allgather(self, value) -> list:
        """Every process's ``value``, in rank order, on every process."""

    @abc.abstractmethod
    def alltoall(self, values: list) -> list:
        """``values[q]`` goes to process q; returns what each process sent this one."""

    @abc.abstractmethod
    def alltoall_columns(self, columns: np.ndarray, counts) -> tuple[np.ndarray, np.ndarray]:
        """The columns of ``columns`` (an array (..., sum(counts)) of the same dtype and leading
        shape on each process) in runs, the first ``counts[0]`` to process 0, the next
        ``counts[1]`` to process 1, and so on; returns the columns sent to this process, joined
        along the last axis in rank order, and how many came from each process."""

    @abc.abstractmethod
    def exchange(self, sends: dict, receives: dict) -> None:
        """Send each array ``sends[q]`` to process q and fill each ``receives[q]`` from it."""

    def abort(self, code: int = 1) -> None:
        """End every process of the run (one that fails alone would leave the others waiting)."""


class SingleProcess(Communicator):
    """One process holds the whole body: every reduction is the value itself."""

    def least(self, value):
        return value

    def any(self, flag):
        return bool(flag)

    def total(self, value):
        return value

    def gather_rows(self, rows):
        return rows

    def gather_columns(self, columns):
        return columns

    def allgather(self, value):
        return [value]

    def alltoall(self, values):
        return list(values)

    def alltoall_columns(self, columns, counts):
        return columns, np.asarray(counts, dtype=np.int64)

    def exchange(self, sends, receives):
        if sends or receives:
            raise ValueError("one process has no neighbours to exchange with")


def _timed(method):
    """``method`` with its wall time added to the communicator's ``seconds``, and an MPI error
    in it raised as `CommunicationFailed` (mpi4py's own, for a dead process, reads "See the
    MPI_ERROR field in MPI_Status for the error code")."""

    @functools.wraps(method)
    def timed(self, *arguments):
        began = time.perf_counter()
        try:
            return method(self, *arguments)
        except self._MPI.Exception as error:
            raise CommunicationFailed(f"{method.__name__} over the {self.size} processes failed at process "
                                      f"{self.rank} (MPI: {_error_text(error)}); another process of the run has "
                                      "likely died") from error
        finally:
            self.seconds += time.perf_counter() - began

    return timed


def _error_text(error) -> str:
    """MPI's words for ``error`` (an mpi4py ``MPI.Exception``), one line."""
    return " ".join(str(error.Get_error_string()).split())


class MPICommunicator(Communicator):
    """The processes of an MPI communicator (default ``MPI.COMM_WORLD``), through mpi4py."""

    def __init__(self, comm=None):
        try:
            from mpi4py import MPI
        except ImportError as error:  # pragma: no cover - depends on the install
            raise ImportError("running over MPI needs mpi4py: pip install 'meshfree[mpi]'") from error
        self._MPI = MPI
        self.comm = MPI.COMM_WORLD if comm is None else comm
        self.rank = self.comm.Get_rank()
        self.size = self.comm.Get_size()
        machine = self.comm.Split_type(MPI.COMM_TYPE_SHARED)
        self.machine_size = machine.Get_size()
        machine.Free()
        self._number, self._flag = np.zeros(1), np.zeros(1, dtype=np.int32)

    # The reductions of every step go through buffers (a few microseconds each; the pickled
    # forms took 20-65 us).
    @_timed
    def least(self, value):
        self._number[0] = value
        self.comm.Allreduce(self._MPI.IN_PLACE, self._number, op=self._MPI.MIN)
        return float(self._number[0])

    @_timed
    def any(self, flag):
        self._flag[0] = 1 if flag else 0
        self.comm.Allreduce(self._MPI.IN_PLACE, self._flag, op=self._MPI.MAX)
        return bool(self._flag[0])

    @_timed
    def total(self, value):
        # Gathered and added in rank order (an MPI sum may add in another order on each process).
        array = np.asarray(value, dtype=np.float64)
        everyone = np.empty((self.size, array.size))
        self.comm.Allgather(np.ascontiguousarray(array.reshape(-1)), everyone)
        result = everyone[0].copy()
        for rank in range(1, self.size):
            result += everyone[rank]
        return float(result[0]) if array.ndim == 0 else result.reshape(array.shape)

    @_timed
    def gather_rows(self, rows):
        rows = np.ascontiguousarray(rows, dtype=np.float64)
        counts = np.empty(self.size, dtype=np.int64)
        self.comm.Allgather(np.array([rows.shape[0]], dtype=np.int64), counts)
        width = rows.shape[1]
        out = np.empty((int(counts.sum()), width))
        sizes = counts * width
        offsets = np.concatenate([[0], np.cumsum(sizes)[:-1]])
        self.comm.Allgatherv(rows, [out, (sizes, offsets), self._MPI.DOUBLE])
        return out

    @_timed
    def gather_columns(self, columns):
        # One gather per leading index into its row of the result: no packing, in the
        # arrays' own dtype (a reference's pairs, 41 MB at 6 643 particles in 3-D, took
        # 0.1 s an update packed into float64 rows and 0.04 s so, waits included).
        columns = np.ascontiguousarray(columns)
        counts = np.empty(self.size, dtype=np.int64)
        self.comm.Allgather(np.array([columns.shape[-1]], dtype=np.int64), counts)
        offsets = np.concatenate([[0], np.cumsum(counts)[:-1]])
        out = np.empty((*columns.shape[:-1], int(counts.sum())), dtype=columns.dtype)
        flat_in, flat_out = _by_leading_index(columns), _by_leading_index(out)
        for row in range(flat_in.shape[0]):
            self.comm.Allgatherv(flat_in[row], [flat_out[row], (counts, offsets)])
        return out

    @_timed
    def allgather(self, value):
        return self.comm.allgather(value)

    @_timed
    def alltoall(self, values):
        return self.comm.alltoall(values)

    @_timed
    def alltoall_columns(self, columns, counts):
        # One exchange per leading index, in the arrays' own dtype, as `gather_columns` (the
        # pairs of a cut, sent pickled, took 0.6 s a cut on the 23 023-particle rod).
        columns = np.ascontiguousarray(columns)
        counts = np.ascontiguousarray(counts, dtype=np.int64)
        received = np.empty(self.size, dtype=np.int64)
        self.comm.Alltoall(counts, received)
        offsets = np.concatenate([[0], np.cumsum(counts)[:-1]])
        received_offsets = np.concatenate([[0], np.cumsum(received)[:-1]])
        out = np.empty((*columns.shape[:-1], int(received.sum())), dtype=columns.dtype)
        flat_in, flat_out = _by_leading_index(columns), _by_leading_index(out)
        for row in range(flat_in.shape[0]):
            self.comm.Alltoallv([flat_in[row], (counts, offsets)], [flat_out[row], (received, received_offsets)])
        return out, received

    @_timed
    def exchange(self, sends, receives):
        MPI = self._MPI
        peers = [*receives, *sends]
        requests = [self.comm.Irecv(buffer, source=rank, tag=17) for rank, buffer in receives.items()]
        requests += [self.comm.Isend(buffer, dest=rank, tag=17) for rank, buffer in sends.items()]
        statuses = [MPI.Status() for _ in requests]
        try:
            MPI.Request.Waitall(requests, statuses)
        except MPI.Exception as error:
            # Each request's status holds its own error (the exception's is MPI_ERR_IN_STATUS).
            failed = {peer: status.Get_error() for peer, status in zip(peers, statuses)
                      if status.Get_error() not in (MPI.SUCCESS, MPI.ERR_PENDING)}
            words = "; ".join(f"process {peer}: {' '.join(MPI.Get_error_string(code).split())}"
                              for peer, code in sorted(failed.items())) or _error_text(error)
            raise CommunicationFailed(f"the halo exchange of process {self.rank} with process"
                                      f"{'es' if len(set(failed or peers)) > 1 else ''} "
                                      f"{', '.join(map(str, sorted(set(failed or peers))))} failed (MPI: {words}); "
                                      "another process of the run has likely died") from error

    def abort(self, code=1):
        self.comm.Abort(code)


def _by_leading_index(columns: np.ndarray) -> np.ndarray:
    """``columns`` (..., n) as (leading indices, n), also where n or a leading size is 0."""
    return columns.reshape(math.prod(columns.shape[:-1]), columns.shape[-1])


#: Variables that MPI launchers set in the processes they start (PMI_* by MPICH's and Intel
#: MPI's Hydra, OMPI_* by Open MPI, PMIX_RANK by a PMIx launcher such as Slurm's ``srun
#: --mpi=pmix``, MV2_* by MVAPICH): without any of them the program was not started by one, and
#: MPI is not loaded (0.1 s). Slurm's own SLURM_PROCID is not one of them: a batch script sets
#: it too, where no launcher started the program.
LAUNCHER_VARIABLES = ("PMI_SIZE", "PMI_RANK", "OMPI_COMM_WORLD_SIZE", "PMIX_RANK", "MV2_COMM_WORLD_SIZE")


def world() -> Communicator:
    """The processes this program was started on: MPI's world where an MPI launcher started it
    (``mpiexec -n N``, `LAUNCHER_VARIABLES`), mpi4py is installed and there is more than one
    process, else `SingleProcess`."""
    if not any(name in os.environ for name in LAUNCHER_VARIABLES):
        return SingleProcess()
    try:
        from mpi4py import MPI
    except ImportError:
        return SingleProcess()
    if MPI.COMM_WORLD.Get_size() == 1:
        return SingleProcess()
    return MPICommunicator(MPI.COMM_WORLD)
