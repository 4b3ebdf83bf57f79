"""The partition of a particle cloud among processes: recursive coordinate bisection.

The cloud is cut across its longest extent into two sets whose particle counts are in the
ratio of the processes each is to hold, and each set is cut again the same way until there is
one set per process (Berger & Bokhari 1987, IEEE Trans. Comput. C-36:570). The sets are compact
boxes, so that the particles a process must borrow from its neighbours (its halo,
`meshfree.parallel.halo`) lie on the faces of its box only. The cut is made on the reference
positions of the variational solid, whose pairs stay fixed until the next reference update.
"""

from __future__ import annotations

import numpy as np

__all__ = ["recursive_bisection"]


def recursive_bisection(points, parts: int) -> np.ndarray:
    """The part (0 .. ``parts`` - 1) of each of the ``points`` (n, d): ``parts`` compact sets of
    particle counts that differ by at most one for each cut made (module docstring).
    Deterministic: equal coordinates are split by particle index."""
    points = np.asarray(points, dtype=np.float64)
    if points.ndim != 2 or points.shape[0] == 0:
        raise ValueError(f"points must have shape (n, d) with n >= 1, got {points.shape}")
    if not np.isfinite(points).all():
        bad = int(np.flatnonzero(~np.isfinite(points).all(axis=1))[0])
        raise ValueError(f"points must be finite; point {bad} is {points[bad].tolist()}")
    if not (isinstance(parts, (int, np.integer)) and 1 <= parts <= points.shape[0]):
        raise ValueError(f"parts must be an integer from 1 to the number of points ({points.shape[0]}), "
                         f"got {parts!r}")
    owner = np.empty(points.shape[0], dtype=np.int64)
    _bisect(points, np.arange(points.shape[0]), 0, int(parts), owner)
    return owner


def _bisect(points, members, first, parts, owner) -> None:
    if parts == 1:
        owner[members] = first
        return
    lower = parts // 2
    own = points[members]
    axis = int(np.argmax(own.max(axis=0) - own.min(axis=0)))
    # Sorted by the coordinate along the cut, then by index (lexsort: last key first).
    order = members[np.lexsort((members, own[:, axis]))]
    split = int(round(members.size * lower / parts))
    _bisect(points, np.sort(order[:split]), first, lower, owner)
    _bisect(points, np.sort(order[split:]), first + lower, parts - lower, owner)
