"""The paper's scenes: the main job's figures and summaries.

Each scene is a function ``scene(outdir: pathlib.Path) -> dict`` registered with :func:`scene`; it
writes its PNG figures into ``outdir`` and returns a JSON-serialisable summary of the numbers it
computed. One file per section of the paper; import it below to register its scenes.
"""

from __future__ import annotations

from collections.abc import Callable

SCENES: dict[str, Callable] = {}


# Seconds each scene took on 2 cores with nothing compiled (one worker of `rotjax scenes --jobs 2`):
# only the order in which worker processes start the scenes (longest first) depends on them; a
# summary.json of an earlier run in the output folder takes precedence.
TYPICAL_SECONDS: dict[str, float] = {
    "fig9_bifurcation_ix_gt_iy": 2,
    "example_2_1_conservation": 5,
    "fig9_bifurcation_ix_eq_iy": 4,
    "fig5a_radial_disc_momentum": 3,
    "fig5b_transverse_disc_momentum": 3,
    "planar_chain_equilibria": 3,
    "string_stiffness_fig6": 4,
    "string_stiffness_fig7": 2,
    "campbell_planar_pendulum": 6,
    "campbell_uj_pendulum": 14,
    "growth_rates_51_vs_55": 4,
    "campbell_chain": 17,
    "example_2_1_steady_rotation": 6,
    "example_2_1_precession": 9,
    "body_beam_settling": 23,
    "beam_hierarchy": 44,
    "sweep_uj_atlas": 8,
    "sweep_eb_departure": 20,
    "sweep_spinup_peak": 8,
    "spinup": 53,
    "design_taper_max_frequency": 28,
    "design_campbell_clearance": 34,
    "design_spinup_lag": 43,
    "design_uj_branch_point": 26,
    "accuracy_tradeoff": 55,
}


def scene(name: str):
    """Register a scene under ``name``."""

    def register(fn):
        if name in SCENES:
            raise ValueError(f"scene {name!r} registered twice")
        SCENES[name] = fn
        return fn

    return register


from . import foundation  # noqa: E402,F401
from . import equilibria  # noqa: E402,F401
from . import string  # noqa: E402,F401
from . import spectra  # noqa: E402,F401
from . import beams  # noqa: E402,F401
from . import simulation  # noqa: E402,F401
from . import sweeps  # noqa: E402,F401
from . import design  # noqa: E402,F401
from . import accuracy  # noqa: E402,F401
