"""Template (`meshfree.specialise`) of a kernel's profiles: its free names ``shape``,
``shape_dq`` and ``shape_dq2`` are a `meshfree.kernels.Kernel` class's three scalar hooks,
bound for each class. Nothing here is compiled on import."""

import numba

DEPENDS_ON = ()
CACHE = False  # the generated module sets it


@numba.njit(cache=CACHE, parallel=True)
def profiles(q, w, dw, d2w):
    """w(q), dw/dq and d2w/dq2 per point."""
    for p in numba.prange(q.size):
        w[p] = shape(q[p])  # noqa: F821 (bound by specialise)
        dw[p] = shape_dq(q[p])  # noqa: F821
        d2w[p] = shape_dq2(q[p])  # noqa: F821
