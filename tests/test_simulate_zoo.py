"""rj.simulate on every model of the zoo, with its default solver and tolerances.

Ground truth: conservation laws. Undamped at constant omega the Jacobi integral is conserved;
undamped in free rotation (planar models) the angular momentum dL/domega and the total energy are.
Small instances, 2 time units: the point is that every model integrates with the defaults, not
accuracy at resolution (tests/test_simulate.py measures that).
"""

from __future__ import annotations

import warnings

import jax.numpy as jnp
import numpy as np
import pytest

import rotjax as rj

M = rj.models
HUB = dict(radius=0.2)
BEAM = dict(length=1.0, EI=1.0, rhoA=1.0)

# name -> (factory, omega for the prescribed run, free run?)
ZOO = {
    "UniversalJointPendulum": (lambda: M.UniversalJointPendulum(Ix=1.0, Iy=0.8, Iz=0.05), 1.3, False),
    "PlanarPendulum": (lambda: M.PlanarPendulum(Ix=1.0, Iy=0.8, Iz=0.05), 1.3, False),
    "BeadOnHoop": (lambda: M.BeadOnHoop(R=0.5, g=9.81), 5.0, False),
    "PlanarChain": (lambda: M.PlanarChain(3, k=[0.0, 1.0, 2.0], g=9.81), 1.0, False),
    "UniversalJointChain": (lambda: M.UniversalJointChain(2, k=1.0, g=9.81), 1.0, False),
    "RadialSpringDisc": (lambda: M.RadialSpringDisc(I=1.0, m=2.0, m1=1.0, k=3.0, r=0.7), 1.0, True),
    "TransverseSpringDisc": (lambda: M.TransverseSpringDisc(I=1.0, m=2.0, m1=1.0, k=3.0, r=0.7), 1.0, True),
    "RigidBodySpringMass": (lambda: M.RigidBodySpringMass(I1=4.0, I2=2.0, I3=1.5, k=0.8, x0=1.0),
                            jnp.array([1.0, 0.3, 0.2]), False),
    "InextensibleBeam(chain)": (lambda: M.InextensibleBeam(n=4, hub=M.Hub(**HUB), **BEAM), 2.0, True),
    "InextensibleBeam(spectral)": (lambda: M.InextensibleBeam(n=4, discretization="spectral", hub=M.Hub(**HUB),
                                                              **BEAM), 2.0, True),
    "LongitudinalRod": (lambda: M.LongitudinalRod(n=4, EA=10.0, hub=M.Hub(**HUB)), 2.0, True),
    "ShearBeam": (lambda: M.ShearBeam(n=4, GA=10.0, hub=M.Hub(**HUB)), 2.0, True),
    "RotatingString": (lambda: M.RotatingString(n=4, k=1.0, sigma=1.5), 0.5, False),
    "ExactBeam": (lambda: M.ExactBeam(n=2, EA=1e3, GA=1e3, rhoI=1e-3, hub=M.Hub(**HUB), **BEAM), 2.0, True),
    "NoShearBeam": (lambda: M.NoShearBeam(n=1, EA=1e3, rhoI=1e-3, hub=M.Hub(**HUB), **BEAM), 2.0, True),
    "EulerBernoulliBeam": (lambda: M.EulerBernoulliBeam(n=1, EA=1e3, rhoI=1e-3, hub=M.Hub(**HUB), **BEAM), 1.0, True),
}
TS = jnp.linspace(0.0, 2.0, 21)


def initial_state(model):
    n = model.n_dof
    q0 = model.undeformed() + 0.02 * jnp.sin(1.0 + jnp.arange(n))
    qd0 = 0.05 * jnp.cos(2.0 + jnp.arange(n))
    return q0, qd0


def relative_range(x):
    x = np.asarray(x)
    return float(np.ptp(x, axis=0).max() / np.abs(x).max())


@pytest.mark.slow
@pytest.mark.parametrize("name", list(ZOO))
def test_every_model_simulates_with_the_defaults(name):
    """Default Kvaerno5 and tolerances (1e-8, 1e-10; the beams with axial strain 1e-8, 1e-6):
    the Jacobi integral's relative range over the run < 1e-6 (constant omega, undamped; < 2e-4 for
    the beams at their looser default, < 1e-7 for ExactBeam at rtol = atol = 1e-10); free planar runs: momentum
    and energy relative range below the same bounds."""
    factory, omega, free = ZOO[name]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", M.StringSpeedWarning)
        model = factory()
        q0, qd0 = initial_state(model)
        sol = rj.simulate(model, TS, q0, qd0, omega=omega)
    assert bool(sol.success) and sol.q.shape == (TS.shape[0], model.n_dof)
    assert float(jnp.max(jnp.abs(sol.q - q0))) > 1e-4  # it moves
    own = model.simulation_tolerances is not None
    # the beams with axial strain default to atol = 1e-6 (see rj.simulate): on this small, soft
    # beam that dominates rtol, and the L-stable solver damps the stiff modes excited by the
    # initial state -- the energy decreases by ~5e-5 (measured); tight explicit tolerances restore
    # conservation, so the drift is the tolerance, not the model
    bound = 2e-4 if own else 1e-6
    assert relative_range(sol.energy) < bound, relative_range(sol.energy)
    if isinstance(model, M.ExactBeam):  # one representative: the tight run is slow (12k steps)
        tight = rj.simulate(model, TS, q0, qd0, omega=omega, rtol=1e-10, atol=1e-10)
        assert relative_range(tight.energy) < 1e-7, relative_range(tight.energy)
    if free:
        sol = rj.simulate(model, TS, q0, qd0, rotation="free", omega0=omega)
        assert bool(sol.success)
        assert relative_range(sol.momentum) < bound and relative_range(sol.energy) < bound
        assert float(np.ptp(np.asarray(sol.omega))) > 1e-6  # the rotation rate does respond
