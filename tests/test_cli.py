"""The command line: `rotjax scenes` (clear errors for bad --out / --only, progress while a scene
runs, `rotjax --out DIR` meaning `rotjax scenes --out DIR`) and `rotjax sweep` (a resumable
sweep into a zarr store, re-run by the same line)."""

import os
import pathlib
import re
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
import xarray as xr
import zarr

import rotjax as rj
from rotjax import _cli
from rotjax._sweeps import _evaluate

MODULE = '''
import jax, jax.numpy as jnp

def peak(omega, k):
    """A damped oscillator's static response and a scalar loop (so a chunk takes a while)."""
    x = jax.lax.fori_loop(0, {n}, lambda i, x: 0.5 * jnp.cos(x) + omega, k)
    return {{"x": x, "r": jnp.stack([omega / k, omega * k])}}
'''


@pytest.fixture
def fake_scenes(monkeypatch):
    from rotjax import scenes

    calls = []

    def quick(outdir):
        calls.append(outdir)
        time.sleep(0.25)
        return {"value": 1.0}

    monkeypatch.setattr(scenes, "SCENES", {"quick": quick})
    return calls


def test_out_that_is_a_file_is_refused_by_name(tmp_path, capsys, fake_scenes):
    f = tmp_path / "afile"
    f.write_text("x")
    assert _cli.main(["scenes", "--out", str(f)]) == 2
    assert "--out" in capsys.readouterr().err and not fake_scenes
    assert _cli.main(["scenes", "--out", str(f / "sub")]) == 2
    err = capsys.readouterr().err
    assert "--out" in err and "cannot be created" in err and "Traceback" not in err


def test_out_without_the_command_means_scenes(tmp_path, capsys, fake_scenes):
    assert _cli.main(["--out", str(tmp_path / "o")]) == 0
    assert fake_scenes == [(tmp_path / "o").resolve()]
    assert (tmp_path / "o" / "summary.json").exists()
    assert _cli.main(["--out", str(tmp_path / "o"), "--list"]) == 0
    assert "quick" in capsys.readouterr().out


def test_only_needs_a_name(tmp_path, capsys, fake_scenes):
    with pytest.raises(SystemExit) as exc:
        _cli.main(["scenes", "--only", "--out", str(tmp_path)])
    assert exc.value.code == 2
    assert "--only: expected at least one argument" in capsys.readouterr().err
    assert not fake_scenes
    assert _cli.main(["scenes", "--only", "nope", "--out", str(tmp_path)]) == 2
    assert "unknown scene(s): nope; available: quick" in capsys.readouterr().err


def test_jobs_must_be_positive(tmp_path, capsys, fake_scenes):
    assert _cli.main(["scenes", "--jobs", "0", "--out", str(tmp_path)]) == 2
    assert "--jobs must be a positive integer, got 0" in capsys.readouterr().err and not fake_scenes
    assert _cli.default_jobs() >= 1


def test_a_running_scene_shows_progress(tmp_path, capsys, fake_scenes, monkeypatch):
    monkeypatch.setattr(_cli, "HEARTBEAT_SECONDS", 0.05)
    assert _cli.main(["scenes", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "scene 1/1 quick" in out and "quick still running" in out and "done in" in out


def test_sweep_command_matches_rj_sweep_and_resumes(tmp_path, capsys, monkeypatch):
    (tmp_path / "clisweep.py").write_text(MODULE.format(n=10))
    monkeypatch.chdir(tmp_path)
    line = ["sweep", "clisweep:peak", "--axis", "omega=0:2:5", "--axis", "k=1,2,4", "--store", "s.zarr",
            "--chunk-size", "4", "--no-progress"]
    assert _cli.main(line) == 0
    out = capsys.readouterr().out
    assert "15 points" in out and "'successful': 15" in out
    monkeypatch.syspath_prepend(str(tmp_path))
    import clisweep

    ref = rj.sweep(clisweep.peak, {"omega": np.linspace(0, 2, 5), "k": np.array([1.0, 2.0, 4.0])}, chunk_size=4,
                   progress=False)
    ds = xr.open_zarr(tmp_path / "s.zarr")
    for name in ("x", "r", "result"):
        np.testing.assert_array_equal(ds[name].values, ref[name].values)
    real = _evaluate.ChunkFunction.__call__
    counted = {"n": 0}

    def counting(self, points, spec):
        counted["n"] += 1
        return real(self, points, spec)

    monkeypatch.setattr(_evaluate.ChunkFunction, "__call__", counting)
    assert _cli.main(line) == 0  # the same line again: complete, nothing computed
    assert counted["n"] == 0
    # a file path works as the module too
    assert _cli.main(["sweep", str(tmp_path / "clisweep.py") + ":peak", "--axis", "omega=0:2:5", "--axis", "k=1,2,4",
                      "--store", "s.zarr", "--chunk-size", "4", "--no-progress"]) == 0


@pytest.mark.parametrize("axes, message", [
    (["omega=0:2", "k=1,2"], r"--axis 'omega=0:2': expected NAME=START:STOP:NUM"),
    (["omega=0:2:x", "k=1,2"], r"NUM a positive integer"),
    (["omega", "k=1,2"], r"--axis 'omega': expected NAME=START:STOP:NUM or NAME=V1,V2"),
    (["omega=1,a", "k=1,2"], r"--axis 'omega=1,a'"),
    (["omega=0:1:3", "omega=1,2"], r"each axis name may be given once"),
])
def test_sweep_command_bad_axes(tmp_path, capsys, monkeypatch, axes, message):
    monkeypatch.chdir(tmp_path)
    line = ["sweep", "clibad:peak", "--store", "b.zarr", "--no-progress"]
    for a in axes:
        line += ["--axis", a]
    assert _cli.main(line) == 2
    err = capsys.readouterr().err
    assert re.search(message, err) and "Traceback" not in err


def test_sweep_command_bad_chunk_size_and_axis_names(tmp_path, capsys, monkeypatch):
    (tmp_path / "clibad2.py").write_text(MODULE.format(n=2))
    monkeypatch.chdir(tmp_path)
    base = ["sweep", "clibad2:peak", "--store", "b.zarr", "--no-progress", "--axis", "omega=0:1:3"]
    assert _cli.main(base + ["--axis", "k=1,2", "--chunk-size", "0"]) == 2
    assert "'chunk_size' must be a positive integer" in capsys.readouterr().err
    assert _cli.main(base + ["--axis", "kk=1,2"]) == 2
    assert re.search(r"fn's arguments .*'kk'", capsys.readouterr().err)


def test_sweep_command_bad_target(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert _cli.main(["sweep", "nosuchmodule:f", "--axis", "a=0:1:2", "--store", "x.zarr"]) == 2
    assert "cannot import module 'nosuchmodule'" in capsys.readouterr().err
    assert _cli.main(["sweep", "nocolon", "--axis", "a=0:1:2", "--store", "x.zarr"]) == 2
    assert "expected MODULE:FUNCTION" in capsys.readouterr().err
    (tmp_path / "m.py").write_text("x = 1\n")
    assert _cli.main(["sweep", "m:f", "--axis", "a=0:1:2", "--store", "x.zarr"]) == 2
    assert "has no function 'f'" in capsys.readouterr().err


@pytest.mark.slow
def test_sweep_command_killed_then_the_same_line_finishes(tmp_path):
    (tmp_path / "clikill.py").write_text(MODULE.format(n=1_500_000))
    line = [sys.executable, "-m", "rotjax._cli", "sweep", "clikill:peak", "--axis", "omega=0:2:6",
            "--axis", "k=1:3:8", "--store", "k.zarr", "--chunk-size", "8", "--no-progress"]
    env = dict(os.environ, PYTHONPATH=str(pathlib.Path(rj.__file__).parents[1]))
    proc = subprocess.Popen(line, cwd=tmp_path, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    try:
        t0 = time.time()
        while time.time() - t0 < 120 and proc.poll() is None:
            time.sleep(0.05)
            try:
                codes = zarr.open_group(str(tmp_path / "k.zarr"), mode="r")["result"][...]
            except Exception:
                continue
            if np.sum(np.all(codes != rj.RESULTS.sweep_pending._value, axis=1)) >= 2:
                break
        assert proc.poll() is None, "the sweep finished before it could be killed"
        proc.send_signal(signal.SIGKILL)
        proc.wait(30)
    finally:
        if proc.poll() is None:
            proc.kill()
    codes = zarr.open_group(str(tmp_path / "k.zarr"), mode="r")["result"][...]
    assert np.any(codes == rj.RESULTS.sweep_pending._value)
    done = subprocess.run(line, cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert "48 points" in done.stdout and "'successful': 48" in done.stdout
    ds = xr.open_zarr(tmp_path / "k.zarr")
    assert np.all(ds["result"].values == 0) and np.all(np.isfinite(ds["x"].values))
