"""Design scenes (issue 12): gradient-based design of rotating beams and of the universal-joint
pendulum with rj.optimize, rj.critical_speed and the design objectives.

Every scene is a demonstration size (a few links, tens of iterations) so that the four together
stay within the main job's budget; the same code scales to fine discretisations
(``scripts/bench_design.py`` times 64 design variables).

Sections: a rectangular cross-section of fixed width and thickness ``t`` per link has
``rhoA = rhoA0 t`` and ``EI = EI0 t^3`` (mass linear, stiffness cubic in the thickness).
"""

from __future__ import annotations

import numpy as np

from . import scene


def _tapered(base, t, ei0=1.0, rho0=1.0):
    import equinox as eqx

    return eqx.tree_at(lambda m: (m.EI, m.rhoA), base, (ei0 * t**3, rho0 * t))


def _campbell_pair(ax, models, labels, omegas, nP, n_modes=3):
    import rotjax as rj

    for (name, model), color in zip(zip(labels, models), ("C0", "C3")):
        rj.campbell(model, omegas, n_modes=n_modes).plot(ax, nP=nP if color == "C0" else None, label=name,
                                                         color=color)
    ax.legend(fontsize=7)


def _profile(ax, ts, labels):
    for (t, name), color in zip(zip(ts, labels), ("C0", "C3")):
        t = np.asarray(t)
        edges = np.linspace(0.0, 1.0, t.size + 1)
        ax.stairs(t, edges, color=color, label=name, lw=1.8)
        ax.stairs(-t, edges, color=color, lw=1.8)
    ax.axhline(0.0, color="0.7", lw=0.6)
    ax.set(xlabel="x / l (root to tip)", ylabel="thickness t (both faces)")
    ax.legend(fontsize=7)


@scene("design_taper_max_frequency")
def design_taper_max_frequency(outdir):
    """(a) A rotating cantilever (inextensible, 6 links, hub radius 0.2 l) of fixed mass whose
    thickness distribution maximises its first in-plane frequency at the operating speed
    omega = 3 (EI0 = rhoA0 = l = 1; t in [0.3, 3]); the optimum beside the uniform beam, with both
    Campbell diagrams."""
    import jax.numpy as jnp
    import matplotlib.pyplot as plt

    import rotjax as rj

    n, omega = 6, 3.0
    base = rj.models.InextensibleBeam(n, EI=jnp.ones(n), rhoA=jnp.ones(n), hub=rj.models.Hub(radius=0.2))
    uniform = jnp.ones(n)
    nu0 = float(rj.natural_frequencies(_tapered(base, uniform), omega, n_modes=1)[0])

    def objective(t):
        return -rj.natural_frequencies(_tapered(base, t), omega, n_modes=1)[0] / nu0

    res = rj.optimize(objective, uniform, equality=lambda t: _tapered(base, t).mass() - 1.0, lower=0.3,
                      upper=3.0, max_steps=200, progress=False)
    best = _tapered(base, res.x)
    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    _profile(axes[0], [uniform, res.x], ["uniform", "optimum"])
    axes[0].set_title("equal mass, max first in-plane frequency at omega = 3")
    _campbell_pair(axes[1], [_tapered(base, uniform), best], ["uniform", "optimum"], jnp.linspace(0.0, 4.0, 21),
                   nP=(1, 2, 3))
    axes[1].axvline(omega, color="0.5", lw=0.8)
    axes[1].set_title("Campbell diagrams (exact linearisation)")
    fig.tight_layout()
    fig.savefig(outdir / "design_taper_max_frequency.png", dpi=120)
    plt.close(fig)
    nu = -float(res.value) * nu0
    return {
        "figure": "design_taper_max_frequency.png",
        "summary": (f"demonstration size (6 links): at equal mass the optimal taper raises the first in-plane "
                    f"frequency at omega = 3 from {nu0:.4f} to {nu:.4f} ({nu / nu0:.2f}x) in "
                    f"{int(res.num_steps)} iterations, kkt {float(res.kkt):.1e}"),
        "thickness": np.asarray(res.x).tolist(),
        "frequency_uniform": nu0,
        "frequency_optimum": nu,
        "mass_violation": float(res.violation),
        "kkt": float(res.kkt),
        "iterations": int(res.num_steps),
        "evaluations": int(res.num_evaluations),
    }


@scene("design_campbell_clearance")
def design_campbell_clearance(outdir):
    """(b) A blade (inextensible, 6 links, hub radius 0.2 l) of minimal mass whose first two
    in-plane frequencies stay at least 10 % away from the 1P-4P lines over the operating range
    omega in [1.75, 1.925] (smooth minimum over 5 rates; t in [0.45, 3]: the thinnest uniform blade
    has its first mode inside the 1P band at the top of the range)."""
    import jax.numpy as jnp
    import matplotlib.pyplot as plt

    import rotjax as rj

    n, delta = 6, 0.1
    base = rj.models.InextensibleBeam(n, EI=jnp.ones(n), rhoA=jnp.ones(n), hub=rj.models.Hub(radius=0.2))
    omegas = jnp.linspace(1.75, 1.925, 5)

    def clearance(t):
        return delta - rj.campbell_margin(_tapered(base, t), omegas, orders=(1, 2, 3, 4), n_modes=2)

    start = jnp.ones(n)
    res = rj.optimize(lambda t: _tapered(base, t).mass(), start, inequality=clearance, lower=0.45, upper=3.0,
                      max_steps=200, progress=False)
    best = _tapered(base, res.x)
    # the constraint's value at the optimum, from the loop (a jax.jit of our own around the margin
    # would hold rotjax's checks as host callbacks: compiled again in every process, 3-5 s)
    margin = float(delta - res.constraints["inequality"][0])
    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    _profile(axes[0], [start, res.x], ["start (uniform)", "minimal mass"])
    axes[0].set_title("minimal mass, modes 1-2 clear of 1P-4P")
    ax = axes[1]
    _campbell_pair(ax, [_tapered(base, start), best], ["start", "minimal mass"], jnp.linspace(0.2, 2.2, 21),
                   nP=(1, 2, 3, 4), n_modes=2)
    ax.axvspan(float(omegas[0]), float(omegas[-1]), color="0.85", zorder=0)
    ax.set_ylim(0, 12)
    ax.set_title("Campbell diagrams; operating range shaded")
    fig.tight_layout()
    fig.savefig(outdir / "design_campbell_clearance.png", dpi=120)
    plt.close(fig)
    m0 = float(_tapered(base, start).mass())
    return {
        "figure": "design_campbell_clearance.png",
        "summary": (f"demonstration size (6 links, 5 rates): minimal mass {float(res.value):.4f} (start {m0:.4f}) with "
                    f"smooth clearance {margin:.4f} >= {delta} from 1P-4P on [1.75, 1.925], {int(res.num_steps)} "
                    f"iterations, kkt {float(res.kkt):.1e}"),
        "thickness": np.asarray(res.x).tolist(),
        "mass": float(res.value),
        "mass_start": m0,
        "clearance": margin,
        "frequencies_at_range_ends": np.asarray(
            [rj.natural_frequencies(best, w, n_modes=2) for w in (omegas[0], omegas[-1])]).tolist(),
        "kkt": float(res.kkt),
        "iterations": int(res.num_steps),
    }


@scene("design_spinup_lag")
def design_spinup_lag(outdir):
    """(c) The spin-up (rj.SpinUp to 6 rad/s in 15 s): the lightest beam (inextensible, 3 links,
    l = 10 m; uniform EI0 = 1.4e4 N m^2, rhoA0 = 1.2 kg/m; t in [0.3, 2]) whose peak lag
    (in-plane tip deflection in the rotating frame) during the spin-up stays below 0.3 m. Simulation by
    diffrax (Tsit5, fixed step 0.02 s), gradients by reverse mode through the solver."""
    import diffrax
    import jax
    import jax.numpy as jnp
    import matplotlib.pyplot as plt

    import rotjax as rj

    n, bound = 3, 0.3
    base = rj.models.InextensibleBeam(n, length=10.0, EI=jnp.full(n, 1.4e4), rhoA=jnp.full(n, 1.2), rhoI=6e-4)
    spin = rj.SpinUp(omega_s=6.0, t_s=15.0)
    ts = jnp.linspace(0.0, 15.0, 76)
    opts = dict(solver=diffrax.Tsit5(), stepsize_controller=diffrax.ConstantStepSize(), dt0=0.02, max_steps=2000)
    beam = lambda t: _tapered(base, t, 1.4e4, 1.2)
    start = jnp.ones(n)
    m0 = float(beam(start).mass())

    def lag_constraint(t):
        return jnp.array([rj.peak_deflection(beam(t), spin, ts, **opts) / bound - 1.0])

    res = rj.optimize(lambda t: beam(t).mass() / m0, start, inequality=lag_constraint, lower=0.3, upper=2.0,
                      max_steps=150, progress=False)
    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    _profile(axes[0], [start, res.x], ["uniform (too soft)", "lightest with lag <= 0.3 m"])
    axes[0].set_title("spin-up design")
    peaks = {}
    for t, name, color in ((start, "uniform", "C0"), (res.x, "optimum", "C3")):
        b = beam(t)
        sol = rj.simulate(b, ts, b.undeformed(), jnp.zeros(n), omega=spin, **opts)
        tip = np.asarray(jax.vmap(b.tip)(sol.q)[:, 1])
        peaks[name] = float(np.max(np.abs(tip)))
        axes[1].plot(np.asarray(ts), tip, color=color, label=f"{name}: peak {peaks[name]:.3f} m")
    axes[1].axhline(-bound, color="0.5", ls=":")
    axes[1].set(xlabel="t [s]", ylabel="tip lag [m] (rotating frame)", title="spin-up to 6 rad/s in 15 s")
    axes[1].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(outdir / "design_spinup_lag.png", dpi=120)
    plt.close(fig)
    return {
        "figure": "design_spinup_lag.png",
        "summary": (f"demonstration size (3 links): the lightest taper with peak lag {peaks['optimum']:.4f} m <= {bound} m "
                    f"has {float(res.value):.3f} of the uniform beam's mass (whose lag is {peaks['uniform']:.3f} m), "
                    f"{int(res.num_steps)} iterations, {int(res.num_evaluations)} simulations with gradients"),
        "thickness": np.asarray(res.x).tolist(),
        "mass_ratio": float(res.value),
        "peak_lag": peaks,
        "kkt": float(res.kkt),
        "iterations": int(res.num_steps),
    }


@scene("design_uj_branch_point")
def design_uj_branch_point(outdir):
    """(d) The universal-joint pendulum (Iy = 0.8, mgl = 1): the inertias (Ix, Iz) nearest a nominal
    (1, 0.25) whose first branch point omega^2 = 1/(Ix - Iz) (Proposition 6.1, computed by
    rj.critical_speed, mode phi2) lies at or beyond the required operating speed 1.3, against the
    closed form (projection onto the half-plane Ix - Iz <= 1/1.3^2). Nominal and optimum are rigid
    bodies (each moment at most the sum of the other two)."""
    import jax.numpy as jnp
    import matplotlib.pyplot as plt

    import rotjax as rj

    w_req, iy = 1.3, 0.8
    nominal = jnp.array([1.0, 0.25])

    def branch_point(x):
        c = rj.critical_speed(rj.models.UniversalJointPendulum(Ix=x[0], Iy=iy, Iz=x[1]), 1.0, mode=jnp.array([0.0, 1.0]),
                              throw=False)
        return jnp.where(c.success, c.omega, jnp.nan)

    res = rj.optimize(lambda x: jnp.sum((x - nominal) ** 2), nominal,
                      inequality=lambda x: jnp.array([w_req - branch_point(x)]), lower=0.01, tol=1e-9,
                      progress=False)
    d = 1.0 / w_req**2
    gap = float(nominal[0] - nominal[1]) - d
    exact = np.asarray(nominal) - 0.5 * gap * np.array([1.0, -1.0])
    w_nom, w_opt = float(branch_point(nominal)), float(branch_point(res.x))
    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    ax = axes[0]
    ix, iz = np.meshgrid(np.linspace(0.7, 1.1, 101), np.linspace(0.1, 0.5, 81))
    wc = np.where(ix > iz, 1.0 / np.sqrt(np.maximum(ix - iz, 1e-12)), np.nan)
    cs = ax.contour(ix, iz, wc, levels=[1.1, 1.2, 1.3, 1.4, 1.5], colors="0.5", linewidths=0.8)
    ax.clabel(cs, fontsize=7, fmt="%.1f")
    ax.contourf(ix, iz, wc, levels=[w_req, 10.0], colors=["#d8ecd8"])
    ax.plot(*np.asarray(nominal), "ko", label=f"nominal: branch point {w_nom:.4f}")
    ax.plot(*np.asarray(res.x), "C3s", label=f"optimum: branch point {w_opt:.6f}")
    ax.plot(*exact, "C2+", ms=12, label="closed form")
    ax.set(xlabel="Ix", ylabel="Iz", title=f"omega_c = (Ix - Iz)^(-1/2); feasible >= {w_req} shaded")
    ax.legend(fontsize=7)
    ax = axes[1]
    omegas = jnp.linspace(0.0, 1.8, 91)
    for x, name, color in ((nominal, "nominal", "C0"), (res.x, "optimum", "C3")):
        p = rj.models.UniversalJointPendulum(Ix=x[0], Iy=iy, Iz=x[1])
        rj.campbell(p, omegas, n_modes=2, kind="undeformed", track=False).plot(ax, label=name, color=color)
    ax.axvline(w_req, color="0.5", ls=":")
    ax.set_title("frequencies of q = 0 (a zero: the branch point)")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(outdir / "design_uj_branch_point.png", dpi=120)
    plt.close(fig)
    err = float(np.max(np.abs(np.asarray(res.x) - exact)))
    return {
        "figure": "design_uj_branch_point.png",
        "summary": (f"demonstration size (2 inertias): the nearest inertias with the branch point at {w_opt:.6f} >= "
                    f"{w_req} are (Ix, Iz) = ({float(res.x[0]):.6f}, {float(res.x[1]):.6f}), {err:.1e} from the closed "
                    f"form; nominal branch point {w_nom:.4f}"),
        "optimum": np.asarray(res.x).tolist(),
        "closed_form": exact.tolist(),
        "error_vs_closed_form": err,
        "branch_point_nominal": w_nom,
        "branch_point_optimum": w_opt,
        "multiplier": float(res.multipliers["inequality"][0]),
        "multiplier_closed_form": 2 * d**1.5 * gap,
        "kkt": float(res.kkt),
    }
