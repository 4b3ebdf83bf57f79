"""`meshfree.parallel.communicator`: an MPI error in a call between the processes becomes a
`CommunicationFailed` that names the call, the processes and MPI's words.

A dead process cannot be made to fail an exchange on demand (the launcher most often ends the
job first, `test_run.py`'s killed process), so these tests hand `MPICommunicator` a stand-in
for the communicator and for ``MPI.Request.Waitall`` that fail as MPICH's do, with mpi4py's
own exception and status objects. They cannot detect an MPI library that fails in another
way (a hang instead of an error)."""

from __future__ import annotations

import types

import numpy as np
import pytest

from meshfree.parallel import CommunicationFailed, MPICommunicator

MPI = pytest.importorskip("mpi4py.MPI")


class _FailingComm:
    """Posts every request; each collective fails as a dead process's peers' do."""

    def Irecv(self, buffer, source, tag):
        return ("receive", source)

    def Isend(self, buffer, dest, tag):
        return ("send", dest)

    def Allreduce(self, *arguments, **options):
        raise MPI.Exception(MPI.ERR_OTHER)


def _communicator(failing_peers, rank=0, size=3):
    """An `MPICommunicator` of ``size`` processes whose exchanges fail with ``failing_peers``."""

    def waitall(requests, statuses):
        for (_, peer), status in zip(requests, statuses):
            status.Set_error(MPI.ERR_OTHER if peer in failing_peers else MPI.SUCCESS)
        raise MPI.Exception(MPI.ERR_IN_STATUS)

    communicator = object.__new__(MPICommunicator)
    communicator._MPI = types.SimpleNamespace(
        Exception=MPI.Exception, Status=MPI.Status, SUCCESS=MPI.SUCCESS, ERR_PENDING=MPI.ERR_PENDING,
        Get_error_string=MPI.Get_error_string, IN_PLACE=MPI.IN_PLACE, MIN=MPI.MIN, MAX=MPI.MAX,
        Request=types.SimpleNamespace(Waitall=waitall))
    communicator.comm, communicator.rank, communicator.size = _FailingComm(), rank, size
    communicator._number, communicator._flag = np.zeros(1), np.zeros(1, dtype=np.int32)
    return communicator


def test_a_failed_exchange_names_the_process_that_failed_it():
    communicator = _communicator(failing_peers={2})
    buffers = {1: np.zeros(3), 2: np.zeros(3)}
    with pytest.raises(CommunicationFailed) as raised:
        communicator.exchange(buffers, {1: np.zeros(3), 2: np.zeros(3)})
    message = str(raised.value)
    assert "halo exchange of process 0 with process 2 failed" in message, message
    assert "process 2: Other MPI error" in message and "process 1:" not in message, message
    assert isinstance(raised.value.__cause__, MPI.Exception)
    assert communicator.seconds > 0.0  # the failed call's time is still counted


def test_a_failed_reduction_names_the_call_and_the_process():
    communicator = _communicator(failing_peers=set(), rank=1, size=4)
    with pytest.raises(CommunicationFailed, match=r"least over the 4 processes failed at process 1 "
                                                  r"\(MPI: Other MPI error\); another process"):
        communicator.least(1.0)


@pytest.mark.parametrize("shape", [(5,), (3, 5), (0,), (3, 0), (2, 2, 0)])
def test_the_column_calls_pass_columns_through_mpi_in_their_dtype(shape):
    """`MPICommunicator.gather_columns` and `alltoall_columns` on MPI's own one-process
    communicator (``COMM_SELF``): the columns come back as sent, in their dtype, also where
    there are none (a part of a 1-D body asked no rows of another block, which failed to
    reshape). One process cannot show the order of several processes' columns; the MPI runs of
    `test_run.py` do."""
    communicator = MPICommunicator(MPI.COMM_SELF)
    columns = np.arange(int(np.prod(shape)), dtype=np.uint32).reshape(shape)
    gathered = communicator.gather_columns(columns)
    sent, counts = communicator.alltoall_columns(columns, [shape[-1]])
    for got in (gathered, sent):
        assert got.dtype == columns.dtype and np.array_equal(got, columns)
    assert list(counts) == [shape[-1]]
