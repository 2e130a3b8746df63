"""Scenes of Section 3: the planar beam hierarchy's relative equilibria and Campbell diagrams."""

from __future__ import annotations

import numpy as np

import jax
import jax.numpy as jnp
import scipy.linalg as sl

from .._equilibria import _equilibrium as eqm
from .._linearization import _linearize as lin
from ..models import EulerBernoulliBeam, ExactBeam, Hub, InextensibleBeam, NoShearBeam
from . import scene
from .._core._compile import filter_jit

EI, EA, GA, RHO = 1.0, 1e4, 1e4, 1.0


def _hierarchy(hub):
    # rhoI = rhoA EI / EA: the rotary inertia of a homogeneous section (keeps the exact beam's
    # mass matrix regular; its effect on these modes is ~1e-4)
    return {
        "exact (u1, u2, alpha)": ExactBeam(n=6, degree=2, EA=EA, GA=GA, rhoI=RHO * EI / EA, hub=hub),
        "no shear (u1, u2)": NoShearBeam(n=4, EA=EA, hub=hub),
        "Euler-Bernoulli (naive)": EulerBernoulliBeam(n=4, EA=EA, hub=hub),
        "inextensible (alpha)": InextensibleBeam(n=8, discretization="spectral", hub=hub),
    }


@scene("beam_hierarchy")
def beam_hierarchy(outdir):
    """Fig. 4's hierarchy side by side: bent relative equilibria (floating hub, c2 != 0) and the
    Campbell diagrams of the exact linearisation (pinned hub): the exact models stiffen, the naive
    Euler-Bernoulli beam softens and diverges beyond omega ~ 3.5 (as does the undeformed
    linearisation of the exact beam; divergence marked x on the axis)."""
    import matplotlib.pyplot as plt

    colors = dict(zip(_hierarchy(Hub()).keys(), ("C0", "C1", "C3", "C2")))
    fig, ax = plt.subplots(1, 2, figsize=(11, 4.2))
    summary = {"figure": "beam_hierarchy.png", "equilibria": {}, "campbell": {}}

    # (a) relative equilibria, floating hub with its centre of mass off the beam line
    hub = Hub(mass=1.0, inertia=0.5, c=(-0.3, 0.3))
    omega_eq = 3.0
    for name, model in _hierarchy(hub).items():
        eq = eqm.equilibrium(model, omega=omega_eq, guess=model.undeformed(), throw=False, max_steps=100)
        # 8 points per element; the spectral beam is one element (a polynomial): 101 points
        line = np.asarray(model.centerline(eq.q, 101 if isinstance(model, InextensibleBeam) else 8))
        tip = np.asarray(model.tip(eq.q))
        ax[0].plot(line[:, 0], line[:, 1], "-", color=colors[name], label=name)
        summary["equilibria"][name] = {"tip": tip.tolist(), "status": eq.message}
    ax[0].plot([0, 1], [0, 0], ":", color="0.6", lw=0.8)
    ax[0].plot(*hub.c, "ko", ms=4)
    ax[0].annotate("hub c.o.m.", np.asarray(hub.c), textcoords="offset points", xytext=(4, 4), fontsize=7)
    ax[0].set(xlabel="x (body frame)", ylabel="y", title=f"relative equilibria, floating hub, omega = {omega_eq:g}")
    ax[0].set_aspect("equal", adjustable="datalim")
    ax[0].legend(fontsize=7)

    # (b) Campbell diagrams about the true equilibria, hub pinned 0.2 behind the root
    omegas = np.linspace(0.0, 6.0, 25)  # QZ per point is cheap; compiles dominate
    pinned = Hub(radius=0.2)
    for name, model in _hierarchy(pinned).items():
        f, unstable = _campbell(model, omegas, "exact")
        _plot(ax[1], omegas, f, unstable, colors[name], "-", name)
        summary["campbell"][name] = {"f1_at_0": float(f[0, 0]), "f1_at_6": float(f[-1, 0]),
                                     "unstable_from": _first(omegas, unstable)}
    exact = _hierarchy(pinned)["exact (u1, u2, alpha)"]
    f, unstable = _campbell(exact, omegas, "undeformed")
    _plot(ax[1], omegas, f, unstable, "C0", "--", "exact, undeformed linearisation")
    summary["campbell"]["exact, undeformed linearisation"] = {
        "f1_at_0": float(f[0, 0]), "unstable_from": _first(omegas, unstable)}
    ax[1].set(title="Campbell diagram (in-plane bending), pinned hub", xlabel="omega", ylabel="frequency")
    ax[1].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(outdir / "beam_hierarchy.png", dpi=120)
    plt.close(fig)
    return summary


@filter_jit
def _operators(model, omegas, kind):
    def one(w):
        if kind == "exact":
            eq = eqm.equilibrium(model, omega=w, guess=model.undeformed(), throw=False)
            q = eq.q
        else:
            q = model.undeformed()
        op = lin._about(model, q, w, "prescribed", kind)
        return op.M, op.G, op.K

    return jax.lax.map(one, omegas)


def _campbell(model, omegas, kind, n_modes=2):
    """Lowest frequencies (sorted; 0 for a divergent mode) and an instability flag per omega: the exact (about the
    relative equilibrium) or undeformed linearisation, eigenvalues of the pencil by QZ (the
    structure-preserving rj.campbell is the library's route; QZ keeps this scene fast)."""
    ms, gs, ks = (np.asarray(a) for a in _operators(model, jnp.asarray(omegas), kind))
    freqs, unstable = [], []
    for m, g, k in zip(ms, gs, ks):
        n = m.shape[0]
        z, i = np.zeros((n, n)), np.eye(n)
        lam = sl.eig(np.block([[z, i], [-k, -g]]), np.block([[i, z], [z, m]]), right=False)
        lam = lam[np.isfinite(lam)]
        scale = max(np.max(np.abs(lam)), 1.0)
        unstable.append(bool(np.max(lam.real) > 1e-7 * scale))
        # a divergent mode (a real pair +-s) counts as frequency 0
        real = np.abs(lam.imag) <= 1e-9 * scale
        f = np.concatenate([np.zeros(int(real.sum()) // 2), np.sort(lam.imag[lam.imag > 1e-9 * scale])])
        freqs.append(np.pad(f[:n_modes], (0, max(0, n_modes - len(f[:n_modes]))), constant_values=np.nan))
    return np.array(freqs), np.array(unstable)


def _plot(ax, omegas, f, unstable, color, style, label):
    for j in range(f.shape[1]):
        ax.plot(omegas, f[:, j], style, color=color, label=label if j == 0 else None)
    if np.any(unstable):
        ax.plot(omegas[unstable], np.zeros(int(unstable.sum())), "x", color=color, ms=5)


def _first(omegas, unstable):
    return float(omegas[np.argmax(unstable)]) if np.any(unstable) else None
