"""Floors: the problems of issue 15's table without rotjax, as bare JAX programs a user could
write by hand, each in a fresh process, so that every target is read beside what JAX, XLA, SciPy
and the dependency stack cost by themselves on this machine in the same run.

``chain``
    ``PlanarChain(N)``'s Lagrangian written here (the same as rotjax's: the child compares its
    frequencies with ``rj.campbell``'s when asked), and one jitted program: the Hessian at every
    rate, Cholesky, two triangular solves, ``eigvalsh``. Whole process with ``import jax`` only;
    cache off, or a warm JAX compilation cache (``JAX_COMPILATION_CACHE_DIR``). ``first - second``
    at N = 64, cache off, is the bare compile of the Campbell row.
``fig9``
    The Fig. 9 pendulum's equilibria at 41 rates, each a jitted optimistix Newton solve with the
    Hessian and the eigenvalues of the state matrix in the same program; the first call (the
    Lagrangian is rotjax's model, called as a plain function), cache off or a warm JAX cache
    (compiled programs only: nothing keeps traces).
``imports``
    The import time of each layer of the stack (``jax``, ``equinox``, ``lineax``, ``optimistix``,
    ``diffrax``, the rest of ``rotjax``) and of ``scipy.linalg``, which JAX imports when it first
    initialises LAPACK (``jax._src.lax.linalg.initialize_lapack``).

``bench_speed.py`` calls these children (``chain_child``, ``fig9_child``, ``imports_child``) and
prints their figures in the baseline column of its rows.
"""

from __future__ import annotations

import textwrap

CHAIN = textwrap.dedent(r"""
    import json, sys, time
    t0 = time.perf_counter()
    import jax, jax.numpy as jnp, numpy as np
    jax.config.update("jax_enable_x64", True)
    t_import = time.perf_counter() - t0
    n, N = int(sys.argv[1]), int(sys.argv[2])
    l = m = k = 1.0 / n; g = 1.0   # PlanarChain(n, l=1/n, m=1/n, k=1/n), its default g

    def lagrangian(q, v, w):  # uniform links hanging from a pivot on the vertical axis, rate w about it
        psi, dpsi = jnp.cumsum(q), jnp.cumsum(v)
        zero = jnp.zeros((1, 2))
        P = jnp.concatenate([zero, jnp.cumsum(l * jnp.stack([jnp.sin(psi), -jnp.cos(psi)], 1), 0)])
        V = jnp.concatenate([zero, jnp.cumsum(l * jnp.stack([jnp.cos(psi), jnp.sin(psi)], 1) * dpsi[:, None], 0)])
        a, b, ua, ub = P[:-1], P[1:], V[:-1], V[1:]
        T = m / 6 * jnp.sum(jnp.sum(ua**2 + ua * ub + ub**2, 1) + w**2 * (a[:, 0]**2 + a[:, 0] * b[:, 0] + b[:, 0]**2))
        return T - m * g * jnp.sum(a[:, 1] + b[:, 1]) / 2 - k * jnp.sum(q**2) / 2

    @jax.jit
    def frequencies(omegas):
        z = jnp.zeros(2 * n)
        def one(w):
            H = jax.hessian(lambda z: lagrangian(z[:n], z[n:], w))(z)
            M, K = H[n:, n:], -H[:n, :n]
            L = jnp.linalg.cholesky(M)
            A = jax.scipy.linalg.solve_triangular(L, K, lower=True)
            A = jax.scipy.linalg.solve_triangular(L, A.T, lower=True)
            return jnp.sqrt(jnp.maximum(jnp.linalg.eigvalsh(A), 0.0))  # a divergence has frequency 0
        return jax.vmap(one)(omegas)

    omegas = jnp.linspace(0.0, 2.0, N)
    t = time.perf_counter(); f = np.asarray(frequencies(omegas)); first = time.perf_counter() - t
    t = time.perf_counter(); np.asarray(frequencies(omegas)); second = time.perf_counter() - t
    out = {"import": t_import, "first": first, "second": second}
    if len(sys.argv) > 3:  # the same problem as rotjax's? (imports rotjax: only outside the timed runs)
        import rotjax as rj
        d = rj.campbell(rj.models.PlanarChain(n, l=l, m=m, k=k), omegas, n_modes=None, kind="undeformed")
        a = np.sort(np.abs(np.asarray(d.frequencies)), 1)
        out["agree"] = float(np.max(np.abs(a - np.sort(f, 1))) / np.max(f))
    print("RESULT " + json.dumps(out))
""")

FIG9 = textwrap.dedent(r"""
    import json, time
    import jax, jax.numpy as jnp, numpy as np, optimistix as optx
    jax.config.update("jax_enable_x64", True)
    import rotjax as rj  # for the model's Lagrangian only: the program below is plain JAX
    pend = rj.models.UniversalJointPendulum(Ix=1.0, Iy=0.8, Iz=0.05, d1=0.02, d2=0.02)

    @jax.jit
    def point(model, q0, w):
        grad = lambda q, w: jax.grad(lambda q: model.lagrangian(q, jnp.zeros(2), w))(q)
        q = optx.root_find(grad, optx.Newton(rtol=1e-10, atol=1e-10), q0, args=w, throw=False).value
        H = jax.hessian(lambda z: model.lagrangian(z[:2], z[2:], w))(jnp.concatenate([q, jnp.zeros(2)]))
        M, B, K = H[2:, 2:], H[2:, :2], -H[:2, :2]
        A = jnp.block([[jnp.zeros((2, 2)), jnp.eye(2)],
                       [-jnp.linalg.solve(M, K), -jnp.linalg.solve(M, B - B.T)]])
        return q, jnp.linalg.eigvals(A)

    def diagram():
        q, out = jnp.array([0.01, 0.01]), []
        for w in np.linspace(0.0, 2.0, 41):
            q, ev = point(pend, q, w)
            out.append(np.asarray(ev))
        return out

    t = time.perf_counter(); diagram(); first = time.perf_counter() - t
    t = time.perf_counter(); diagram(); second = time.perf_counter() - t
    print("RESULT " + json.dumps({"first": first, "second": second}))
""")

IMPORTS = textwrap.dedent(r"""
    import json, time
    out, t = {}, time.perf_counter()
    for name in ("jax", "equinox", "lineax", "optimistix", "diffrax", "rotjax", "scipy.linalg"):
        __import__(name)
        now = time.perf_counter(); out[name] = now - t; t = now
    print("RESULT " + json.dumps(out))
""")


def _child(run, result_line, code, args, pythonpath, jax_cache=None):
    """``(wall, cpu, result)`` of one fresh process of ``code``; ``jax_cache``: a JAX compilation
    cache directory (rotjax's own cache is off in every child)."""
    import sys

    extra = {} if jax_cache is None else {"JAX_COMPILATION_CACHE_DIR": str(jax_cache),
                                          "JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS": "0"}
    wall, cpu, so, se, rc = run([sys.executable, "-c", code, *map(str, args)], pythonpath=pythonpath,
                                cache="off", env_extra=extra)
    if rc:
        raise RuntimeError(f"floor child failed (rc {rc}):\n{se[-2000:]}")
    return wall, cpu, result_line(so)


def chain_child(run, result_line, n, n_rates, pythonpath, jax_cache=None, check=False):
    return _child(run, result_line, CHAIN, [n, n_rates] + (["check"] if check else []), pythonpath, jax_cache)


def fig9_child(run, result_line, pythonpath, jax_cache=None):
    return _child(run, result_line, FIG9, [], pythonpath, jax_cache)


def imports_child(run, result_line, pythonpath):
    return _child(run, result_line, IMPORTS, [], pythonpath)
