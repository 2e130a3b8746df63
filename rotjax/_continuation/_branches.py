"""Assembly of the bifurcation diagram: branches traced both ways from a point, special points
registered once (whichever branch meets them), branch switching at branch points, and the
conversion of the scaled points into :class:`~rotjax.Branch` / :class:`~rotjax.SpecialPoint`.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from .._core._host import one_blas_thread
from .._core._results import RESULTS
from .._linearization import _linearize as lin
from .._linearization._stability import STABILITY_LABELS  # the one definition (linearisation room)
from ._arclength import Tracer
from ._detectors import Found
from ._diagram import Branch, Diagram, SpecialPoint
from ._kernels import Point

SWITCH_RETRIES = (1.0, 0.25, 1.0 / 16)  # first steps onto a crossing branch, in units of the stepper's step


@dataclasses.dataclass
class _Special:
    """A registered special point (scaled unknowns) and what is known about it."""

    found: Found
    detail: str
    branch: int
    momentum: float
    directions: tuple
    family: np.ndarray | None
    branches: list = dataclasses.field(default_factory=list)
    tangents: list = dataclasses.field(default_factory=list)


def _polyline_distance(u: np.ndarray, pts: np.ndarray) -> float:
    if len(pts) == 1:
        return float(np.linalg.norm(u - pts[0]))
    a, b = pts[:-1], pts[1:]
    d = b - a
    t = np.clip(np.einsum("ij,ij->i", u - a, d) / np.maximum(np.einsum("ij,ij->i", d, d), 1e-300), 0, 1)
    return float(np.min(np.linalg.norm(a + t[:, None] * d - u, axis=1)))


@one_blas_thread
def _state_eigenvalues(m, c, g, k) -> np.ndarray:
    """The ``2n`` eigenvalues of the state matrix, sorted by imaginary, then real part."""
    n = m.shape[-1]
    a = np.zeros((2 * n, 2 * n))
    a[:n, n:] = np.eye(n)
    a[n:] = -np.linalg.solve(m, np.concatenate([k, c + g], axis=1))
    lam = np.linalg.eigvals(a)
    return lam[np.lexsort((lam.real, lam.imag))]


def spectra(tracer: Tracer):
    """``spectra(points) -> (eigenvalues (N, 2n), stability codes (N,), momenta (N,))``: from the
    linearisation of each point (computed with it by the point kernel); the ``2n`` eigenvalues of
    its state matrix ``[[0, I], [-M^-1 K, -M^-1 (C + G)]]`` by LAPACK on the host (sorted by
    imaginary, then real part; nothing to compile for small eigenproblems); the stability by
    :func:`rotjax.stability_code` on the concrete matrices (its spectrum route chosen per point
    from the structure; only the routes met are compiled)."""

    def run(points):
        eig, codes, mom = [], [], []
        for p in points:
            mat = tracer.linearized(p).matrices
            m, c, g, k = mat.M, mat.C, mat.G, mat.K
            eig.append(_state_eigenvalues(m, c, g, k))
            li = lin.Linearization(M=m, C=c, G=g, K=k, q=np.zeros(0), omega=np.zeros(()))
            codes.append(int(lin.stability_code(li)))
            mom.append(float(mat.momentum))
        return np.array(eig), np.array(codes, int), np.array(mom)

    return run


class Builder:
    """Collects branches and special points of one diagram.

    ``spectra(points)`` returns ``(eigenvalues, stability codes, momenta)`` of points;
    ``origin``/``scale`` convert the scaled parameter back (``origin + scale * s``)."""

    def __init__(self, tracer: Tracer, spectra, origin: float, scale: float, bounds: tuple[float, float],
                 max_branches: int):
        self.tr, self.spectra = tracer, spectra
        self.origin, self.scale = origin, scale
        self.bounds = bounds
        self.nq = tracer.problem.model.n_dof
        self.kind = tracer.problem.kind
        self.max_branches = max_branches
        self.branches, self.polylines, self.specials, self.queue = [], [], [], []
        self.truncated = False
        self.failures: set[str] = set()  # names of RESULTS items

    # -- special points -------------------------------------------------------------------
    def _match(self, found: Found) -> int | None:
        """The registered special point ``found`` is (same kind, same state within 1e-6 and same
        parameter within 1e-6, both relative; the parameter compared in its own units, so that
        points close together in a wide range stay apart)."""
        u = np.asarray(found.point.u)
        lam = self.origin + self.scale * u[-1]
        for k, s in enumerate(self.specials):
            v = np.asarray(s.found.point.u)
            mu = self.origin + self.scale * v[-1]
            if (s.found.kind == found.kind and np.linalg.norm(u[:-1] - v[:-1]) <= 1e-6 * (1.0 + np.linalg.norm(v[:-1]))
                    and abs(lam - mu) <= 1e-6 * (1.0 + abs(mu))):
                return k
        return None

    def _physical(self, us: np.ndarray):
        """``(parameter, omega, q)`` of scaled unknowns ``us`` (rows)."""
        par = self.origin + self.scale * us[:, -1]
        omega = par if self.kind == "omega" else us[:, -2]
        return par, omega, us[:, : self.nq]

    def register(self, pts: list[Point], found_at: dict[int, Found], origin: str, ends: tuple) -> int:
        bid = len(self.branches)
        u = np.stack([np.asarray(p.u) for p in pts])
        eig, code, mom = self.spectra(pts)
        special = np.full(len(pts), -1)
        for i, found in found_at.items():
            k = self._match(found)
            if k is None:
                k = len(self.specials)
                tangent = np.asarray(pts[i].tangent)
                info = found.detector.inspect(self.tr, found, tangent)
                self.specials.append(_Special(found, info.detail, bid, float(mom[i]), info.directions, info.family))
                if info.directions:
                    self.queue.append(k)
            s = self.specials[k]
            s.tangents.append(np.asarray(pts[i].tangent))
            if bid not in s.branches:
                s.branches.append(bid)
            special[i] = k
        par, omega, q = self._physical(u)
        code = np.asarray(code, int)
        self.branches.append(Branch(
            parameter=par, omega=omega, momentum=np.asarray(mom, float), q=q.copy(),
            stability=np.array([STABILITY_LABELS[c] for c in code]), stability_code=code,
            eigenvalues=np.asarray(eig), stiffness_eigenvalues=np.stack([np.asarray(p.stiffness) for p in pts]),
            special=special, origin=origin, ends=tuple(ends)))
        self.polylines.append(u)
        for end in ends:
            if end in ("step_failed", "max_points", "switch_failed"):
                self.failures.add("continuation_" + end)
            elif end == "outside_model_validity":
                self.failures.add(end)
        return bid

    def on_existing(self, u: np.ndarray) -> bool:
        tol = 0.02 * self.tr.stepper.max_step
        return any(_polyline_distance(u, pl) < tol for pl in self.polylines)

    # -- branches -------------------------------------------------------------------------
    def trace_both(self, p0: Point, origin: str, *, skip_backward: bool = False, skip_forward: bool = False) -> int:
        """Trace from ``p0`` along its tangent and back (``skip_*``: that half starts at a bound)."""
        h = self.tr.stepper.step
        fp, fk, fe = ([p0], {}, "boundary") if skip_forward else self.tr.half(p0, h)
        if skip_backward:
            bp, bk, be = [p0], {}, "boundary"
        else:
            back = self.tr.reversed(p0)
            bp, bk, be = ([p0], {}, "step_failed") if back is None else self.tr.half(back, h)
        nb = len(bp) - 1
        pts = bp[1:][::-1] + fp
        found = {nb - i: f for i, f in bk.items() if i > 0}
        found.update({nb + i: f for i, f in fk.items()})
        return self.register(pts, found, origin, (be, fe))

    def _start_on(self, s: _Special, d: np.ndarray) -> tuple[Point | None, str]:
        """The first point of the crossing branch along ``d`` from the branch point: a corrected
        point about one step away (shorter steps tried if Newton falls back onto the known
        branch or fails); ``(None, 'boundary')`` if the crossing branch leaves the range."""
        p, t1 = s.found.point, s.tangents[0]
        sin12 = np.sqrt(max(1.0 - float(np.dot(t1, d)) ** 2, 0.0))
        lo, hi = self.tr.lo, self.tr.hi
        reason = "switch_failed"
        for factor in SWITCH_RETRIES:
            h0 = factor * self.tr.stepper.step
            q = self.tr.solve(p.u + h0 * d, d, d)
            if q is None:
                continue
            off = (q.u - p.u) - np.dot(q.u - p.u, t1) * t1
            if np.linalg.norm(off) < 0.3 * h0 * sin12:
                continue  # Newton fell back onto the known branch
            if not lo <= q.u[-1] <= hi:
                reason = "boundary"
                continue
            return q, ""
        return None, reason

    def switch(self, k: int) -> None:
        s = self.specials[k]
        for t2 in s.directions:
            if any(abs(float(np.dot(t2, tk))) > 0.95 for tk in s.tangents):
                continue  # that branch has been traced through this point already
            (fwd, fwhy), (bwd, bwhy) = self._start_on(s, t2), self._start_on(s, -t2)
            if fwd is None and bwd is None:
                if "boundary" not in (fwhy, bwhy):
                    s.detail += " (switch failed)"
                    self.failures.add("continuation_switch_failed")
                continue
            h = self.tr.stepper.step
            fp, fk, fe = ([], {}, fwhy) if fwd is None else self.tr.half(fwd, h)
            bp, bk, be = ([], {}, bwhy) if bwd is None else self.tr.half(bwd, h)
            middle = dataclasses.replace(s.found.point, tangent=t2)
            pts = bp[::-1] + [middle] + fp
            nb = len(bp)
            found = {nb - 1 - i: f for i, f in bk.items()}
            found[nb] = s.found._replace(point=middle)
            found.update({nb + 1 + i: f for i, f in fk.items()})
            self.register(pts, found, f"switch at special point {k}", (be, fe))

    def run_queue(self) -> None:
        while self.queue:
            if len(self.branches) >= self.max_branches:
                self.truncated = True
                self.failures.add("continuation_max_branches")
                break
            self.switch(self.queue.pop(0))

    # -- the result -----------------------------------------------------------------------
    def diagram(self, name: str, stats: dict, result=None) -> Diagram:
        sps = []
        for k, s in enumerate(self.specials):
            p = s.found.point
            par, omega, q = self._physical(np.asarray(p.u)[None])
            fam = fam_par = None
            if s.family is not None:
                fam_par, _, fam = self._physical(np.asarray(s.family))
            sps.append(SpecialPoint(
                kind=s.found.kind, parameter=float(par[0]), omega=float(omega[0]), momentum=s.momentum,
                q=np.array(q[0]), multiplicity=s.found.multiplicity, detail=s.detail, branch=s.branch,
                branches=tuple(s.branches), family=None if fam is None else np.array(fam), family_parameter=fam_par))
        if result is None:
            order = ("continuation_switch_failed", "continuation_step_failed", "outside_model_validity",
                     "continuation_max_points", "continuation_max_branches")
            result = getattr(RESULTS, next((r for r in order if r in self.failures), "successful"))
        return Diagram(tuple(self.branches), tuple(sps), name, self.bounds, stats, result)
