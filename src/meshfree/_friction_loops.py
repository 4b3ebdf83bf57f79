"""Template (`meshfree.specialise`) of the friction loop of the contacts.

Its free name ``slip(tangential_speed, normal_impulse, parameters) -> speed`` is a tangential
law's `meshfree.tangential.TangentialLaw.slip_kernel`, bound for each law by
`TangentialLaw.loops`. The loop keeps the direction of a particle's tangential velocity, sets
its magnitude to the law's speed held to [0, the speed before], and books the kinetic energy
removed as that particle's heat. Nothing here is compiled on import.
"""

import numba
import numpy as np

DEPENDS_ON = ()
CACHE = False  # the generated module sets it


@numba.njit(cache=CACHE)
def plane_friction(velocity, acceleration, mass, in_contact, reaction, normal, parameters, kick, approach, centred,
                   friction_heat, step_heat, impulse):
    """The law at the particles in contact with a plane of unit ``normal``. The normal
    impulse per unit mass of the kick is ``kick max(reaction, 0)``, the reaction the plane
    gave, plus with ``approach`` the approach velocity ``max(-U.n, 0)`` that the contact
    condition then stops (`meshfree.boundaries.RigidAnvil`; a penalty plane's springs stop it
    themselves, `meshfree.contacts.Contact`).

    With ``centred`` the heat is the kinetic energy removed at the whole step the kick is
    centred on, of the velocity ``U - kick a / 2`` (the one the energy account measures,
    `meshfree.integrators.CentralDifference.synchronised_velocity`): so booked, the account
    closes to the integrator's second order. Without it (the rigid anvil's, kept so that test
    7's answers stay those validated) it is the half-step velocity's energy change, which
    leaves a first-order error where the tangential acceleration at the surface is large
    (measured on the penalty plane: 4.8 % of the energy of an oblique impact at C = 0.2,
    halving with C). ``impulse`` receives the momentum changed; returns the heat [J]."""
    dim = normal.size
    total = 0.0
    for a in range(dim):
        impulse[a] = 0.0
    for i in range(mass.size):
        step_heat[i] = 0.0
        if in_contact[i] <= 0.5:
            continue
        along = 0.0
        for a in range(dim):
            along += velocity[i, a] * normal[a]
        tangential = 0.0
        for a in range(dim):
            component = velocity[i, a] - along * normal[a]
            tangential += component * component
        tangential = np.sqrt(tangential)
        push = kick * max(reaction[i], 0.0)
        if approach:
            push += max(-along, 0.0)
        if tangential == 0.0 or push <= 0.0:
            continue
        speed = min(max(slip(tangential, push, parameters), 0.0), tangential)  # noqa: F821
        scale = speed / tangential  # 0: it sticks
        heat = 0.0
        for a in range(dim):
            change = (scale - 1.0) * (velocity[i, a] - along * normal[a])
            if centred:
                heat -= change * (velocity[i, a] - 0.5 * kick * acceleration[i, a] + 0.5 * change)
            impulse[a] += mass[i] * change
            velocity[i, a] += change
        if not centred:
            heat = 0.5 * tangential * tangential * (1.0 - scale * scale)
        step_heat[i] = heat
        friction_heat[i] += heat
        total += mass[i] * heat
    return total
