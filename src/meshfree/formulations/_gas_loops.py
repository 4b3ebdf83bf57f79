"""Template (`meshfree.specialise`) of the viscous pressure of the compiled gas step.

Its free name ``viscous_pressure(density, smoothing_length, sound_speed, compression,
parameters) -> q`` is the artificial viscosity's `ArtificialViscosity.pressure_kernel`, bound
for each viscosity by `meshfree.specialise.specialised`. Nothing here is compiled on import.
"""

import numba

DEPENDS_ON = ()
CACHE = False  # the generated module sets it


@numba.njit(cache=CACHE, parallel=True)
def compression_pressure(density, smoothing_length, sound_speed, velocity_gradient, parameters, q):
    """q per particle from the compression rate s = max(-dU/dX F^-1, 0) of a one-dimensional
    motion; returns whether any q is non-zero."""
    nonzero = 0
    for i in numba.prange(density.size):
        L = velocity_gradient[i, 0, 0]
        compression = max(-(0.5 * (L + L)), 0.0)
        q[i] = viscous_pressure(density[i], smoothing_length[i], sound_speed[i], compression, parameters)  # noqa: F821
        if q[i] != 0.0:
            nonzero += 1
    return nonzero > 0
