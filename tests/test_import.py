"""``import rotjax`` leaves the libraries of the design room unloaded until they are used (checked in
a fresh process: this suite has imported everything already), and the entry points that load them
on first use work there."""

import os
import pathlib
import subprocess
import sys

import rotjax as rj

# Not loaded by ``import rotjax``. diffrax (and with it optimistix and lineax) is: rotjax.RESULTS
# subclasses diffrax.RESULTS at import, so that diffrax's and optimistix's outcomes promote to it.
LAZY = ("optax",)

CHILD = """
import sys
import jax.numpy as jnp
import rotjax as rj

lazy = {lazy!r}
print("loaded at import:", sorted(m for m in lazy if m in sys.modules))
pendulum = rj.models.PlanarPendulum(Ix=1.0, Iy=2.0, Iz=0.5)
eq = rj.equilibrium(pendulum, omega=2.0, guess=[1.0])
print("equilibrium:", f"{{float(jnp.cos(eq.q[0])):.6f}}", eq.message)
sol = rj.simulate(pendulum, jnp.linspace(0.0, jnp.pi, 3), [0.1], [0.0], omega=0.0)
print("simulate:", jnp.round(sol.q[:, 0], 3) + 0.0, sol.message)
res = rj.optimize(lambda x: jnp.sum(x**2), jnp.array([2.0, 0.0]), equality=lambda x: x[0] + x[1] - 1.0,
                  lower=0.0, progress=False)
print("optimize:", jnp.round(res.x, 6), res.message)
print("loaded after use:", sorted(m for m in lazy if m in sys.modules))
"""


def test_import_leaves_optax_unloaded_until_used():
    env = {k: v for k, v in os.environ.items() if not k.startswith("JAX_")}
    env["PYTHONPATH"] = os.pathsep.join([str(pathlib.Path(rj.__file__).parents[1]), env.get("PYTHONPATH", "")])
    r = subprocess.run([sys.executable, "-c", CHILD.format(lazy=LAZY)], capture_output=True, text=True, env=env,
                       timeout=600)
    assert r.returncode == 0, r.stderr[-2000:]
    lines = r.stdout.splitlines()
    assert lines == [
        "loaded at import: []",
        "equilibrium: 0.166667 converged",
        "simulate: [ 0.1  0.  -0.1] success",
        "optimize: [0.5 0.5] converged",
        f"loaded after use: {sorted(LAZY)}",
    ], r.stdout
