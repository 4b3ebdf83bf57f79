"""The partition of a particle cloud among processes: recursive coordinate bisection.

The cloud is cut across its longest extent into two sets whose particle counts (or weights:
the work of each particle, `work_weights`) are in the ratio of the processes each is to hold,
and each set is cut again the same way until there is one set per process (Berger & Bokhari
1987, IEEE Trans. Comput. C-36:570). The sets are compact boxes, so that the particles a
process must borrow from its neighbours (its halo, `meshfree.parallel.halo`) lie on the faces
of its box only. The cut is made on the reference positions of the variational solid, whose
pairs stay fixed until the next reference update.

Each particle's weight is its pairs times a cost per pair, one at first. Where the parts'
measured work drifts apart by more than `LoadBalance`'s threshold (a part whose material
update or boundary costs more per pair: a body of a costly material beside one of a cheap
material, a plastic face beside an elastic rod), each particle's cost is scaled by its part's measured time per
weight (`measured_costs`) and the body is cut again.
"""

from __future__ import annotations

import numpy as np
from attrs import field, frozen

__all__ = ["recursive_bisection", "work_weights", "measured_costs", "imbalance", "LoadBalance"]


def _positive_fraction(instance, attribute, value):
    if not (isinstance(value, (int, float)) and not isinstance(value, bool) and np.isfinite(value) and value > 0.0):
        raise ValueError(f"{attribute.name} must be a finite number > 0 (a fraction of the mean work, e.g. 0.1), "
                         f"got {value!r}")


def _steps(instance, attribute, value):
    if not (isinstance(value, (int, np.integer)) and not isinstance(value, bool) and value >= 1):
        raise ValueError(f"{attribute.name} must be an integer >= 1 (steps), got {value!r}")


@frozen(kw_only=True)
class LoadBalance:
    """When a run over processes cuts its body again between reference updates (module
    docstring). Every ``every`` steps (and at least ``every`` steps after the last cut) the
    processes' own work since the last cut is compared: where the busiest did more than
    ``1 + threshold`` times the mean (`imbalance`), the particles' costs are measured again and
    the body is cut. A cut gathers the whole body and makes the parts again, as at a reference
    update, so the answers stay one process's, bit for bit."""

    threshold: float = field(default=0.1, validator=_positive_fraction)
    every: int = field(default=100, validator=_steps)

    def decide(self, measured: float, trial: float | None, balancing: bool) -> str:
        """What a check of the work does, at ``measured`` `imbalance` since the last cut:
        "undone" where the last cut was a rebalance made at imbalance ``trial`` and did not
        lower it (the work did not follow the particles: a step's fixed costs, the same on
        every process however few its particles, outweighed theirs; no rebalance follows in
        the run), "cut" past the threshold while rebalances are still made (``balancing``),
        else "kept"."""
        if trial is not None and not measured < trial:
            return "undone"
        if trial is None and balancing and measured > self.threshold:
            return "cut"
        return "kept"


def imbalance(seconds) -> float:
    """How much more the busiest process worked than the mean: max / mean - 1 (0 when none
    worked)."""
    seconds = np.asarray(seconds, dtype=np.float64)
    mean = float(seconds.mean())
    return float(seconds.max()) / mean - 1.0 if mean > 0.0 else 0.0


def measured_costs(cost, weights, owner, seconds) -> np.ndarray:
    """Each particle's cost per pair after its part's measured work: ``cost`` times its part
    q's time per weight, ``seconds[q] / W_q`` with ``W_q`` the sum of ``weights`` (pairs times
    ``cost``, the weights of the last cut) over q's particles, over the body's mean time per
    weight. A cut on pairs times these costs gives each part the measured work it would have
    had, had every particle cost what its part's did; parts that did no measured work keep
    their costs."""
    cost, weights = np.asarray(cost, dtype=np.float64), np.asarray(weights, dtype=np.float64)
    seconds = np.asarray(seconds, dtype=np.float64)
    held = np.bincount(owner, weights=weights, minlength=seconds.size)
    if not (seconds.sum() > 0.0 and held.sum() > 0.0):
        return cost.copy()
    per_weight = np.divide(seconds, held, out=np.zeros_like(seconds), where=held > 0.0)
    mean = seconds.sum() / held.sum()
    scale = np.where((seconds > 0.0) & (held > 0.0), per_weight / mean, 1.0)
    return cost * scale[owner]


def recursive_bisection(points, parts: int, weights=None) -> np.ndarray:
    """The part (0 .. ``parts`` - 1) of each of the ``points`` (n, d): ``parts`` compact sets of
    particle counts that differ by at most one for each cut made (module docstring), or with
    ``weights`` (one number >= 0 per point, not all 0) of weights that differ by at most the
    largest weight for each cut. Deterministic: equal coordinates are split by particle index."""
    points = np.asarray(points, dtype=np.float64)
    if points.ndim != 2 or points.shape[0] == 0:
        raise ValueError(f"points must have shape (n, d) with n >= 1, got {points.shape}")
    if not np.isfinite(points).all():
        bad = int(np.flatnonzero(~np.isfinite(points).all(axis=1))[0])
        raise ValueError(f"points must be finite; point {bad} is {points[bad].tolist()}")
    if not (isinstance(parts, (int, np.integer)) and 1 <= parts <= points.shape[0]):
        raise ValueError(f"parts must be an integer from 1 to the number of points ({points.shape[0]}), "
                         f"got {parts!r}")
    if weights is not None:
        weights = _checked_weights(weights, points.shape[0])
    owner = np.empty(points.shape[0], dtype=np.int64)
    _bisect(points, weights, np.arange(points.shape[0]), 0, int(parts), owner)
    return owner


def _checked_weights(weights, count) -> np.ndarray:
    weights = np.asarray(weights, dtype=np.float64)
    expected = f"weights must be {count} finite numbers >= 0 (one per point), not all 0; got an array of shape"
    if weights.shape != (count,):
        raise ValueError(f"{expected} {weights.shape}")
    valid = np.isfinite(weights) & (weights >= 0.0)
    if not valid.all():
        raise ValueError(f"{expected} {weights.shape} with {float(weights[~valid][0])}")
    if not weights.sum() > 0.0:
        raise ValueError(f"{expected} {weights.shape} of zeros")
    return weights


def work_weights(row_bounds, transpose_bounds) -> np.ndarray:
    """The weight of each particle for a partition: its pairs, those of its row and of its
    transposed row (`meshfree.formulations.reference`), which the kinematics and the force
    gather of every step walk. A Taylor rod's face, whose supports the updates have grown,
    weighs more and is cut into a smaller part. A particle's own work (its material update)
    and the boundaries' are left out; docs/parallel.md measures the balance this gives."""
    return ((row_bounds[:, -1] - row_bounds[:, 0]) + (transpose_bounds[:, -1] - transpose_bounds[:, 0])).astype(
        np.float64)


def _bisect(points, weights, members, first, parts, owner) -> None:
    if parts == 1:
        owner[members] = first
        return
    lower = parts // 2
    own = points[members]
    axis = int(np.argmax(own.max(axis=0) - own.min(axis=0)))
    # Sorted by the coordinate along the cut, then by index (lexsort: last key first).
    order = members[np.lexsort((members, own[:, axis]))]
    if weights is None:
        split = int(round(members.size * lower / parts))
    else:
        # The first point past which the lower side holds its share of the weight, keeping at
        # least one point per process on either side.
        below = np.cumsum(weights[order])
        split = int(np.searchsorted(below, below[-1] * lower / parts)) + 1
        split = min(max(split, lower), members.size - (parts - lower))
    _bisect(points, weights, np.sort(order[:split]), first, lower, owner)
    _bisect(points, weights, np.sort(order[split:]), first + lower, parts - lower, owner)
