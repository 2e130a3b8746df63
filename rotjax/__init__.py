"""rotjax: mechanics of rotating structures (Baillieul & Levi 1991) in JAX.

Results are float64 by default: importing rotjax enables ``jax_enable_x64``. Pass float32 arrays
(parameters and states) to compute in single precision.

Compiled programs are kept in JAX's persistent compilation cache, so a second process (a notebook
restart, the second run of a script) does not compile them again. The cache lives in
``$ROTJAX_CACHE_DIR`` if set, else ``$XDG_CACHE_HOME/rotjax/jax`` (``~/.cache/rotjax/jax``);
``ROTJAX_CACHE_DIR=off`` disables it. A cache directory the user gave JAX itself
(``JAX_COMPILATION_CACHE_DIR`` or ``jax.config``) is left alone.

Beside it, in ``rotjax-traces/``, rotjax keeps its traced programs (``jax.export``), so that a
second process does not trace and lower them either (``ROTJAX_TRACE_CACHE=off`` disables this;
what is kept, and when it is reused: :mod:`rotjax._core._traces`).
"""

import os as _os

import jax as _jax

_jax.config.update("jax_enable_x64", True)

from ._core import _traces  # noqa: E402


def _enable_compilation_cache() -> None:
    choice = _os.environ.get("ROTJAX_CACHE_DIR")
    if choice is not None and choice.strip().lower() in ("", "0", "off", "false", "no", "none"):
        return
    if _jax.config.jax_compilation_cache_dir:  # the user's own choice
        return
    if choice is None:
        base = _os.environ.get("XDG_CACHE_HOME") or _os.path.join(_os.path.expanduser("~"), ".cache")
        choice = _os.path.join(base, "rotjax", "jax")
    try:
        _os.makedirs(choice, exist_ok=True)
    except OSError:  # read-only home and the like: run without a cache
        return
    _jax.config.update("jax_compilation_cache_dir", choice)
    _traces.set_directory(choice)
    _jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.05)
    _jax.config.update("jax_persistent_cache_min_entry_size_bytes", 0)


_enable_compilation_cache()

from . import models  # noqa: E402
from ._core._mechanics import (  # noqa: E402
    acceleration,
    damping_matrix,
    effective_potential,
    energy,
    euler_lagrange_residual,
    free_acceleration,
    generalized_momentum,
    gyroscopic_matrix,
    lagrangian,
    mass_matrix,
    momentum,
    stiffness_matrix,
    vector_field,
)
from ._linearization._linearize import Linearization, linearization_series, linearize, linearize_series  # noqa: E402
from ._linearization._series import LinearizationSeries, series_coefficients  # noqa: E402
from ._linearization._stability import STABILITY_LABELS, stability, stability_code  # noqa: E402
from ._linearization._targets import (  # noqa: E402
    AboutEquilibrium,
    AboutPoint,
    AboutUndeformed,
    AbstractLinearizationTarget,
    SeriesInOmega,
)
from ._linearization._spectrum import Spectrum, eigenvalue_derivatives, mac, pencil_spectrum, spectrum  # noqa: E402
from ._linearization._campbell import CampbellDiagram, campbell  # noqa: E402
from ._linearization._tracking import track_modes  # noqa: E402
from ._linearization._compare import Comparison, compare_linearizations  # noqa: E402
from ._equilibria._equilibrium import Equilibrium, amended_potential, equilibrium  # noqa: E402
from ._linearization._routh import free_linearization  # noqa: E402
from ._core._results import RESULTS, RotjaxError  # noqa: E402
from ._continuation._arclength import PseudoArclength  # noqa: E402
from ._continuation._continuation import continuation  # noqa: E402
from ._continuation._detectors import AbstractDetector, BranchPoint, DegeneratePoint, Fold  # noqa: E402
from ._continuation._diagram import Branch, Diagram, SpecialPoint  # noqa: E402
from ._linearization._locality import Locality, locality  # noqa: E402
from ._core._model import AbstractModel, Validity, ValidityWarning  # noqa: E402
from ._core._validate import option, parameter  # noqa: E402
from .models._continuum import ResolutionWarning  # noqa: E402
from ._simulation._profiles import SpinUp  # noqa: E402
from ._simulation._divergence import DivergenceGuard  # noqa: E402
from ._simulation._simulate import SimulationError, simulate  # noqa: E402
from ._simulation._solution import Solution  # noqa: E402
from ._sweeps._sweep import sweep  # noqa: E402
from ._design._critical import CriticalSpeed, critical_speed  # noqa: E402
from ._design._optimize import AugmentedLagrangian, DesignResult, optimize  # noqa: E402
from ._design._objectives import (  # noqa: E402
    campbell_margin,
    natural_frequencies,
    peak_deflection,
    smooth_max,
    smooth_min,
)
from ._accuracy._converge import Convergence, converge  # noqa: E402
from ._accuracy._choose import ModelChoice, choose_model  # noqa: E402
from ._accuracy._series_model import SeriesModel  # noqa: E402

from ._version import __version__  # noqa: E402

__all__ = [
    "AbstractDetector",
    "AboutEquilibrium",
    "AboutPoint",
    "AboutUndeformed",
    "AbstractLinearizationTarget",
    "AbstractModel",
    "Branch",
    "BranchPoint",
    "campbell",
    "campbell_margin",
    "CampbellDiagram",
    "choose_model",
    "compare_linearizations",
    "Comparison",
    "amended_potential",
    "acceleration",
    "AugmentedLagrangian",
    "continuation",
    "critical_speed",
    "CriticalSpeed",
    "converge",
    "Convergence",
    "damping_matrix",
    "DegeneratePoint",
    "Diagram",
    "DivergenceGuard",
    "DesignResult",
    "effective_potential",
    "eigenvalue_derivatives",
    "energy",
    "equilibrium",
    "Equilibrium",
    "euler_lagrange_residual",
    "Fold",
    "free_acceleration",
    "free_linearization",
    "generalized_momentum",
    "gyroscopic_matrix",
    "lagrangian",
    "linearize",
    "Linearization",
    "LinearizationSeries",
    "mac",
    "Locality",
    "locality",
    "mass_matrix",
    "ModelChoice",
    "models",
    "momentum",
    "option",
    "parameter",
    "natural_frequencies",
    "optimize",
    "peak_deflection",
    "pencil_spectrum",
    "PseudoArclength",
    "RESULTS",
    "RotjaxError",
    "series_coefficients",
    "SeriesInOmega",
    "SeriesModel",
    "SimulationError",
    "simulate",
    "smooth_max",
    "smooth_min",
    "Solution",
    "SpecialPoint",
    "spectrum",
    "Spectrum",
    "SpinUp",
    "STABILITY_LABELS",
    "stability",
    "stability_code",
    "stiffness_matrix",
    "sweep",
    "track_modes",
    "ResolutionWarning",
    "Validity",
    "ValidityWarning",
    "vector_field",
]
