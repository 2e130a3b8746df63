"""Claims no set-up may hide: ``import rotjax`` alone gives float64 (checked in a fresh process, not
through this suite's conftest), the main job (``rotjax scenes``) runs end to end on one cheap scene,
and the spectral beam warns above its degree limit."""

import json
import os
import subprocess
import sys

import numpy as np
import pytest

import rotjax as rj
from rotjax.models.inextensible import SPECTRAL_WARN_DEGREE

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def _fresh_python(code, **kw):
    env = {k: v for k, v in os.environ.items() if not k.startswith("JAX_")}  # no JAX_ENABLE_X64 from outside
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env,
                          timeout=600, **kw)


def test_import_alone_gives_float64():
    code = (
        "import jax\n"
        "assert not jax.config.jax_enable_x64, 'x64 already on before rotjax'\n"
        "import rotjax as rj, jax.numpy as jnp\n"
        "m = rj.mass_matrix(rj.models.PlanarPendulum(Ix=1.0, Iy=2.0, Iz=0.5), jnp.array([0.3]), 1.0)\n"
        "print(jax.config.jax_enable_x64, m.dtype, jnp.asarray(1.0).dtype)\n"
    )
    r = _fresh_python(code)
    assert r.returncode == 0, r.stderr[-2000:]
    assert r.stdout.split() == ["True", "float64", "float64"], r.stdout


def test_main_job_runs_two_scenes_on_two_processes(tmp_path):
    """``rotjax scenes --jobs 2 --only string_stiffness_fig7 string_stiffness_fig6``: each scene in
    its own worker process; both PNGs are written and summary.json holds both scenes' numbers in
    the order asked for (the order-2 series is closer to the exact c(x) than order 0, and the FE
    string is close to the exact c at omega_c / 2 — both facts of Section 5.2, not of this run)."""
    out = tmp_path / "out"
    code = "import sys; from rotjax._cli import main; sys.exit(main(sys.argv[1:]))"
    r = subprocess.run([sys.executable, "-c", code, "scenes", "--jobs", "2", "--only", "string_stiffness_fig7",
                        "string_stiffness_fig6", "--out", str(out)], capture_output=True, text=True, timeout=900)
    assert r.returncode == 0, (r.stdout[-2000:], r.stderr[-2000:])
    assert "on 2 process(es)" in r.stdout
    summary = json.loads((out / "summary.json").read_text())
    assert list(summary) == ["string_stiffness_fig7", "string_stiffness_fig6"]
    for s in summary.values():
        assert "error" not in s, s
        png = out / s["figure"]
        assert png.read_bytes()[:8] == PNG_MAGIC and png.stat().st_size > 5000
    s = summary["string_stiffness_fig6"]
    # numbers of the scene, against closed forms written here
    k, sigma, rho, l = 1.0, 1.5, 1.0, 1.0
    assert np.isclose(s["omega_c"], np.pi / 2 * np.sqrt(k / rho) / l, rtol=1e-12)  # cos(a l) = 0
    assert np.isclose(s["omega"], s["omega_c"] / 2, rtol=1e-12)
    x = np.linspace(0.0, l, 201)
    a = s["omega"] * np.sqrt(rho / k)
    exact = k * (1 - np.sin(a * l) / (sigma * a * l * np.cos(a * x)))
    c0 = k * (1 - 1 / sigma)
    c2 = c0 + rho * s["omega"] ** 2 / sigma * (l**2 / 6 - x**2 / 2)
    np.testing.assert_allclose(s["max_error_order0"], np.max(np.abs(c0 - exact)), rtol=1e-9)
    np.testing.assert_allclose(s["max_error_order2"], np.max(np.abs(c2 - exact)), rtol=1e-9)
    assert s["max_error_fe_n32"] < 1e-2 * np.max(np.abs(exact))
    assert (out / "summary.md").exists()


def test_spectral_beam_warns_above_its_degree_limit():
    with pytest.warns(RuntimeWarning, match=r"above degree 40 .*ill-conditioned.*discretization='chain'"):
        rj.models.InextensibleBeam(n=SPECTRAL_WARN_DEGREE + 1, discretization="spectral")
    assert SPECTRAL_WARN_DEGREE == 40
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        rj.models.InextensibleBeam(n=SPECTRAL_WARN_DEGREE, discretization="spectral")  # at the limit: silent
        rj.models.InextensibleBeam(n=SPECTRAL_WARN_DEGREE + 1)  # the chain never warns for its size
