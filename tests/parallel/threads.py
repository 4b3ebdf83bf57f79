"""Processes as threads of the test process: the collective calls of
`meshfree.parallel.communicator.Communicator` that a component makes together with the other
processes (``allgather``, ``alltoall``, ``alltoall_columns``, ``gather_rows``, ``gather_columns``), for tests without MPI."""

from __future__ import annotations

import threading

import numpy as np


class Threads:
    """One of ``size`` threads that act as processes (module docstring)."""

    def __init__(self, rank, size, board, barrier):
        self.rank, self.size, self._board, self._barrier = rank, size, board, barrier

    def allgather(self, value):
        self._board[self.rank] = value
        self._barrier.wait()
        gathered = list(self._board)
        self._barrier.wait()
        return gathered

    def alltoall(self, values):
        return [sent[self.rank] for sent in self.allgather(list(values))]

    def alltoall_columns(self, columns, counts):
        sent = self.alltoall([columns[..., start:start + count] for start, count in
                              zip(np.concatenate([[0], np.cumsum(counts)[:-1]]), counts)])
        return np.concatenate([np.array(part) for part in sent], axis=-1), np.array([part.shape[-1] for part in sent])

    def gather_rows(self, rows):
        return np.concatenate(self.allgather(np.array(rows, dtype=np.float64)), axis=0)

    def gather_columns(self, columns):
        return np.concatenate(self.allgather(np.array(columns)), axis=-1)


def together(size, build):
    """``build(communicator)`` on ``size`` threads; every thread's result, or the error raised."""
    board, barrier = [None] * size, threading.Barrier(size, timeout=120)
    results = [None] * size

    def one(rank):
        try:
            results[rank] = build(Threads(rank, size, board, barrier))
        except Exception as error:  # (the test compares what each raised)
            results[rank] = error

    threads = [threading.Thread(target=one, args=(rank,)) for rank in range(size)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    return results
