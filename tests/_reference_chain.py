"""Hand-derived, hand-vectorised numpy equations of the rotating planar chain of uniform rods.

Independent of rotjax: written from the kinetic and potential energies in absolute link angles
psi = cumsum(q), with the mass matrix M_jk = a_jk cos(psi_j - psi_k). Used by the tests (as ground
truth) and by scripts/bench_chain.py (as the numpy baseline).
"""

import numpy as np


def coefficients(l, m):
    """a_jk = sum_i (m_i/3) l_j l_k ([j,k < i] + ([j < i][k <= i] + [j <= i][k < i])/2 + [j,k <= i])."""
    n = len(l)
    idx = np.arange(n)
    # below[i, j] = [j <= i - 1], upto[i, j] = [j <= i] (link i runs from joint i-1 to joint i)
    below = (idx[None, :] < idx[:, None]).astype(float)
    upto = (idx[None, :] <= idx[:, None]).astype(float)
    w = m / 3.0
    a = (
        np.einsum("i,ij,ik->jk", w, below, below)
        + 0.5 * np.einsum("i,ij,ik->jk", w, below, upto)
        + 0.5 * np.einsum("i,ij,ik->jk", w, upto, below)
        + np.einsum("i,ij,ik->jk", w, upto, upto)
    )
    return a * np.outer(l, l)


def mass_matrix(q, l, m, a=None):
    """Mass matrix in relative joint angles q: T^T M_psi T, T lower-triangular ones."""
    a = coefficients(l, m) if a is None else a
    psi = np.cumsum(q)
    mpsi = a * np.cos(psi[:, None] - psi[None, :])
    # T^T X T = reverse-cumsum over rows and columns
    return np.cumsum(np.cumsum(mpsi[::-1, ::-1], axis=0), axis=1)[::-1, ::-1]


def acceleration(q, qdot, omega, l, m, k, d, g, a=None):
    """qddot of the rotating chain, from the hand-derived equations in absolute angles."""
    a = coefficients(l, m) if a is None else a
    n = len(l)
    psi = np.cumsum(q)
    psid = np.cumsum(qdot)
    diff = psi[:, None] - psi[None, :]
    mpsi = a * np.cos(diff)
    quad = (a * np.sin(diff)) @ (psid**2)
    x = np.cumsum(l * np.sin(psi))
    xa = np.concatenate([[0.0], x[:-1]])
    xb = x
    upto = np.tri(n)  # upto[i, j] = [j <= i]
    below = np.tri(n, k=-1)
    dx = l * np.cos(psi)  # d x_i / d psi_j = dx_j [j <= i]
    dz = l * np.sin(psi)  # d z_i / d psi_j = dz_j [j <= i]
    wm = m / 3.0
    # d(rot)/d psi_j = 1/2 w^2 sum_i w_i [(2 xa_i + xb_i) dxa_i/dpsi_j + (xa_i + 2 xb_i) dxb_i/dpsi_j]
    drot = 0.5 * omega**2 * dx * (wm * (2 * xa + xb) @ below + wm * (xa + 2 * xb) @ upto)
    dgrav = 0.5 * g * dz * ((m @ below) + (m @ upto))
    # generalised forces of springs/dampers, Q_q = -k q - d qdot, mapped to psi: Q_psi = T^{-T} Q_q
    qq = -k * q - d * qdot
    qpsi = qq - np.concatenate([qq[1:], [0.0]])
    psidd = np.linalg.solve(mpsi, qpsi - quad + drot - dgrav)
    return np.concatenate([[psidd[0]], np.diff(psidd)])
