"""rj.sweep: labelled results, outcomes as data, compiled once, zarr stores that resume after a
SIGKILL bit for bit, stores of other sweeps refused, bounded memory, progress."""

import json
import os
import pathlib
import signal
import subprocess
import sys
import textwrap
import time

import equinox as eqx
import jax.numpy as jnp
import numpy as np
import pytest
import xarray as xr
import zarr

import rotjax as rj
from rotjax._sweeps import _evaluate

PEND = rj.models.UniversalJointPendulum(Ix=1.0, Iy=0.8, Iz=0.05, d1=0.02, d2=0.02)
TRACES = {"n": 0}


def poly(a, b):
    TRACES["n"] += 1  # runs once per trace, not per point
    return {"s": a + 2.0 * b, "v": jnp.stack([a, b, a * b]), "root": jnp.sqrt(a - 0.25)}


A = np.linspace(0.0, 1.0, 5)
B = np.array([-1.0, 0.5, 2.0])


def bits(x):
    x = np.ascontiguousarray(np.asarray(x))
    return x.view(np.uint8)


def test_grid_values_coordinates_dims_and_nonfinite_points():
    ds = rj.sweep(poly, {"a": A, "b": B}, chunk_size=4, progress=False, dims={"v": ("k",)})
    assert dict(ds.sizes) == {"a": 5, "b": 3, "k": 3}
    assert ds["s"].dims == ("a", "b") and ds["v"].dims == ("a", "b", "k")
    np.testing.assert_array_equal(ds["a"], A)
    np.testing.assert_array_equal(ds["b"], B)
    aa, bb = np.meshgrid(A, B, indexing="ij")
    ok = aa >= 0.25  # sqrt of a negative number -> NaN: the point failed, all its outputs NaN
    np.testing.assert_array_equal(ds["result"].values == 0, ok)
    assert np.all(ds["result"].values[~ok] == rj.RESULTS.sweep_nonfinite._value)
    np.testing.assert_allclose(ds["s"].values[ok], (aa + 2 * bb)[ok], rtol=0, atol=1e-15)
    np.testing.assert_allclose(ds["v"].values[ok], np.stack([aa, bb, aa * bb], -1)[ok], rtol=0, atol=1e-15)
    np.testing.assert_allclose(ds["root"].values[ok], np.sqrt(aa[ok] - 0.25), rtol=1e-15)
    assert np.all(np.isnan(ds["s"].values[~ok])) and np.all(np.isnan(ds["v"].values[~ok]))
    meanings = ds["result"].attrs["flag_meanings"].split()
    values = list(ds["result"].attrs["flag_values"])
    assert meanings[values.index(int(rj.RESULTS.sweep_nonfinite._value))] == "sweep_nonfinite"
    assert ds.attrs["function"].endswith(":poly") and ds.attrs["rotjax_version"] == rj.__version__
    assert ds.attrs["axes"] == "a b" and ds.attrs["failed_points"] == int((~ok).sum())
    assert "created" in ds.attrs


def test_compiled_once_for_all_chunks_and_reused():
    TRACES["n"] = 0
    axes = {"a": np.linspace(0.3, 1.0, 7), "b": np.linspace(0, 1, 6)}
    rj.sweep(poly, axes, chunk_size=5, progress=False)  # 7 x 6 points in blocks of (1, 5): 14 chunks
    assert TRACES["n"] == 2  # eval_shape (outputs' shapes) + one jit trace; not one per chunk
    rj.sweep(poly, axes, chunk_size=5, progress=False)
    assert TRACES["n"] == 3  # the compiled chunk function is kept (only eval_shape again)


def test_list_of_points():
    pts = [{"a": 0.3, "b": 1.0}, {"a": 0.5, "b": -2.0}, {"a": 0.9, "b": 0.0}]
    ds = rj.sweep(poly, pts, chunk_size=2, progress=False)
    assert ds["s"].dims == ("point",)
    np.testing.assert_array_equal(ds["a"].values, [0.3, 0.5, 0.9])
    np.testing.assert_allclose(ds["s"].values, [0.3 + 2.0, 0.5 - 4.0, 0.9], rtol=1e-15)


def tilted(omega, tilt):
    eq = rj.equilibrium(PEND, omega=omega, guess=jnp.stack([0.0 * tilt, tilt]), max_steps=4, throw=False)
    return {"q": eq.q, "newton": eq.result}


def test_solver_outcomes_become_the_result_variable():
    omegas, tilts = np.array([0.5, 1.2, 2.0]), np.array([0.2, 1.0, 1.45])
    ds = rj.sweep(tilted, {"omega": omegas, "tilt": tilts}, progress=False, dims={"q": ("dof",)})
    # reference: each point solved on its own, concretely
    for i, w in enumerate(omegas):
        for j, t in enumerate(tilts):
            eq = rj.equilibrium(PEND, omega=w, guess=jnp.array([0.0, t]), max_steps=4, throw=False)
            assert int(ds["result"][i, j]) == int(eq.result._value)
            if bool(eq.success):
                np.testing.assert_allclose(ds["q"].values[i, j], eq.q, rtol=1e-12, atol=1e-14)
            else:
                assert np.all(np.isnan(ds["q"].values[i, j]))
    codes = set(np.unique(ds["result"].values).tolist())
    assert 0 in codes and int(rj.RESULTS.newton_max_steps._value) in codes  # both kinds occur here
    with pytest.raises(rj.RotjaxError, match=r"rotjax.sweep: \d+ of 9 solves failed"):
        rj.sweep(tilted, {"omega": omegas, "tilt": tilts}, progress=False, throw=True)


def guarded(a):
    return {"x": eqx.error_if(a, a > 0.5, "a is above 0.5") * 2.0}


def test_points_that_raise_are_marked_and_the_others_kept():
    a = np.linspace(0.0, 1.0, 6)
    ds = rj.sweep(guarded, {"a": a}, chunk_size=3, progress=False)
    bad = a > 0.5
    assert np.all(ds["result"].values[bad] == rj.RESULTS.sweep_raised._value)
    np.testing.assert_array_equal(ds["result"].values[~bad], 0)
    np.testing.assert_allclose(ds["x"].values[~bad], 2 * a[~bad])
    assert np.all(np.isnan(ds["x"].values[bad]))
    errors = json.loads(ds.attrs["errors"])
    assert len(errors) == bad.sum() and "a is above 0.5" in errors[0]["error"]
    assert errors[0]["point"]["a"] == pytest.approx(a[bad][0])


# ---- stores --------------------------------------------------------------------------------


def test_store_is_the_dataset_and_equals_the_in_memory_run(tmp_path):
    axes = {"a": A, "b": B}
    mem = rj.sweep(poly, axes, chunk_size=4, progress=False)
    ds = rj.sweep(poly, axes, chunk_size=4, store=tmp_path / "s.zarr", progress=False)
    disk = xr.open_zarr(tmp_path / "s.zarr")
    for d in (ds, disk):
        assert set(d.data_vars) == set(mem.data_vars) and set(d.coords) == set(mem.coords)
        for name in mem.data_vars:
            assert d[name].dims == mem[name].dims and d[name].dtype == mem[name].dtype
            np.testing.assert_array_equal(bits(d[name].values), bits(mem[name].values))
    assert disk.attrs["function"] == mem.attrs["function"] and disk.attrs["failed_points"] == mem.attrs["failed_points"]
    # zarr chunks are the sweep's chunks: (1, 3) blocks of the (5, 3) grid
    assert zarr.open_group(str(tmp_path / "s.zarr"))["s"].chunks == (1, 3)


def test_partial_store_reads_pending_points(tmp_path, monkeypatch):
    calls = {"n": 0}
    real = _evaluate.ChunkFunction.__call__

    def two_then_stop(self, points, spec):
        calls["n"] += 1
        if calls["n"] > 2:
            raise KeyboardInterrupt  # Ctrl-C during the third chunk
        return real(self, points, spec)

    monkeypatch.setattr(_evaluate.ChunkFunction, "__call__", two_then_stop)
    with pytest.raises(KeyboardInterrupt):
        rj.sweep(poly, {"a": A, "b": B}, chunk_size=3, store=tmp_path / "p.zarr", progress=False)
    part = xr.open_zarr(tmp_path / "p.zarr")
    codes = part["result"].values
    assert np.all(codes[:2] != rj.RESULTS.sweep_pending._value)  # two chunks (rows) written
    assert np.all(codes[2:] == rj.RESULTS.sweep_pending._value)
    assert np.all(np.isnan(part["s"].values[2:]))
    monkeypatch.setattr(_evaluate.ChunkFunction, "__call__", real)
    calls["n"] = 0
    counted = {"n": 0}

    def counting(self, points, spec):
        counted["n"] += 1
        return real(self, points, spec)

    monkeypatch.setattr(_evaluate.ChunkFunction, "__call__", counting)
    done = rj.sweep(poly, {"a": A, "b": B}, chunk_size=3, store=tmp_path / "p.zarr", progress=False)
    assert counted["n"] == 3  # only the three missing chunks
    mem = rj.sweep(poly, {"a": A, "b": B}, chunk_size=3, progress=False)
    np.testing.assert_array_equal(bits(done["s"].values), bits(mem["s"].values))


SLOW_MODULE = '''
import jax, jax.numpy as jnp

def slow(a, b):
    """Deliberately slow per point (a long scalar loop), so a chunk takes a noticeable time."""
    x = jax.lax.fori_loop(0, 1_500_000, lambda i, x: jnp.sin(x) * 0.5 + a, b)
    return {"x": x, "y": jnp.stack([x * a, x + b])}
'''


def _slow_axes():
    return {"a": np.linspace(0.1, 1.0, 6), "b": np.linspace(-1.0, 1.0, 8)}


def test_sigkill_mid_sweep_then_same_call_finishes_only_the_rest_bit_for_bit(tmp_path, monkeypatch):
    (tmp_path / "sweepmod_kill.py").write_text(SLOW_MODULE)
    store = tmp_path / "k.zarr"
    script = textwrap.dedent(f"""
        import sys; sys.path.insert(0, {str(tmp_path)!r})
        import numpy as np, rotjax as rj, sweepmod_kill
        rj.sweep(sweepmod_kill.slow, {{"a": np.linspace(0.1, 1.0, 6), "b": np.linspace(-1.0, 1.0, 8)}},
                 chunk_size=8, store={str(store)!r}, progress=False)
    """)
    env = dict(os.environ, PYTHONPATH=str(pathlib.Path(rj.__file__).parents[1]))
    proc = subprocess.Popen([sys.executable, "-c", script], env=env)
    try:
        t0 = time.time()
        done = 0
        while time.time() - t0 < 120 and proc.poll() is None:
            time.sleep(0.05)
            try:
                codes = zarr.open_group(str(store), mode="r")["result"][...]
                done = int(np.sum(np.all(codes != rj.RESULTS.sweep_pending._value, axis=1)))
            except Exception:
                continue
            if done >= 2:
                break
        assert proc.poll() is None, "the sweep finished before it could be killed"
        proc.send_signal(signal.SIGKILL)
        proc.wait(30)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == -signal.SIGKILL
    monkeypatch.syspath_prepend(str(tmp_path))
    import sweepmod_kill

    codes = zarr.open_group(str(store), mode="r")["result"][...]
    missing = int(np.sum(np.any(codes == rj.RESULTS.sweep_pending._value, axis=1)))
    assert 0 < missing < 6
    real = _evaluate.ChunkFunction.__call__
    counted = {"n": 0}

    def counting(self, points, spec):
        counted["n"] += 1
        return real(self, points, spec)

    monkeypatch.setattr(_evaluate.ChunkFunction, "__call__", counting)
    resumed = rj.sweep(sweepmod_kill.slow, _slow_axes(), chunk_size=8, store=store, progress=False)
    assert counted["n"] == missing
    fresh = rj.sweep(sweepmod_kill.slow, _slow_axes(), chunk_size=8, progress=False)
    assert np.all(resumed["result"].values == 0)
    for name in ("x", "y", "result"):
        np.testing.assert_array_equal(bits(resumed[name].values), bits(fresh[name].values))


def test_store_of_another_sweep_is_refused(tmp_path):
    store = tmp_path / "o.zarr"
    rj.sweep(poly, {"a": A, "b": B}, store=store, progress=False)
    with pytest.raises(ValueError, match=r"holds a different sweep \(axis 'a': 5 values in \[0, 1\] in the store, "
                                         r"6 values in \[0, 1\] here\)"):
        rj.sweep(poly, {"a": np.linspace(0, 1, 6), "b": B}, store=store, progress=False)
    with pytest.raises(ValueError, match=r"axes: \['a', 'b'\] in the store, \['b', 'a'\] here"):
        rj.sweep(poly, {"b": B, "a": A}, store=store, progress=False)
    with pytest.raises(ValueError, match=r"function: .*:poly in the store, .*:guarded here"):
        rj.sweep(guarded, {"a": A}, store=store, progress=False)
    with pytest.raises(ValueError, match=r"chunk layout"):
        rj.sweep(poly, {"a": A, "b": B}, chunk_size=2, store=store, progress=False)
    with pytest.raises(ValueError, match=r"different sweep"):  # resume=False never overwrites another sweep
        rj.sweep(poly, {"a": A + 1, "b": B}, store=store, progress=False, resume=False)
    other = tmp_path / "notasweep"
    other.mkdir()
    (other / "data.txt").write_text("mine")
    with pytest.raises(ValueError, match=r"not a rotjax sweep store"):
        rj.sweep(poly, {"a": A, "b": B}, store=other, progress=False)
    assert (other / "data.txt").read_text() == "mine"


def test_resume_false_starts_the_same_sweep_over(tmp_path, monkeypatch):
    store = tmp_path / "r.zarr"
    rj.sweep(poly, {"a": A, "b": B}, chunk_size=3, store=store, progress=False)
    real = _evaluate.ChunkFunction.__call__
    counted = {"n": 0}

    def counting(self, points, spec):
        counted["n"] += 1
        return real(self, points, spec)

    monkeypatch.setattr(_evaluate.ChunkFunction, "__call__", counting)
    rj.sweep(poly, {"a": A, "b": B}, chunk_size=3, store=store, progress=False)
    assert counted["n"] == 0  # complete: nothing to do
    rj.sweep(poly, {"a": A, "b": B}, chunk_size=3, store=store, progress=False, resume=False)
    assert counted["n"] == 5


def test_progress_bar_and_silence(capsys):
    rj.sweep(poly, {"a": A, "b": B}, chunk_size=3, progress=True)
    err = capsys.readouterr().err
    assert "100%" in err and "15/15" in err and "pt/s" in err
    rj.sweep(poly, {"a": A, "b": B}, chunk_size=3, progress=False)
    assert capsys.readouterr().err == ""


MEMORY_SCRIPT = '''
import resource, sys, numpy as np, jax.numpy as jnp, rotjax as rj

def wide(a, b):
    return {"v": jnp.sin(a + b * jnp.arange(32.0))}   # 32 floats per point: 256 MB for 10^6 points

axes = {"a": np.linspace(0, 1, 1000), "b": np.linspace(0, 1, 1000)}
# warm-up: the same chunk shape, so that its compile is not counted
rj.sweep(wide, {"a": axes["a"][:20], "b": axes["b"]}, chunk_size=20_000, progress=False)
before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
ds = rj.sweep(wide, axes, chunk_size=20_000, store=sys.argv[1], progress=False)
after = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
print(before, after, int(ds.sizes["a"] * ds.sizes["b"]), int((ds["result"] != 0).sum()),
      float(ds["v"][999, 999, 31]))
'''


@pytest.mark.slow
def test_a_million_points_in_bounded_memory(tmp_path):
    script = tmp_path / "mem.py"
    script.write_text(MEMORY_SCRIPT)
    env = dict(os.environ, PYTHONPATH=str(pathlib.Path(rj.__file__).parents[1]))
    out = subprocess.run([sys.executable, str(script), str(tmp_path / "m.zarr")], env=env, capture_output=True,
                         text=True, timeout=900, check=True).stdout.split()
    before, after, n, failed, last = int(out[0]), int(out[1]), int(out[2]), int(out[3]), float(out[4])
    assert n == 10**6 and failed == 0
    assert last == pytest.approx(np.sin(1.0 + 31.0), rel=1e-12)
    # The results are 256 MB; a chunk is 5 MB. Peak memory grows by a constant that does not depend
    # on the number of points (measured 26-66 MB on this machine, the same at 2.5e5 points as at
    # 1e6: allocator and thread-pool noise), never by the results: holding them would be >= 256 MB.
    assert (after - before) * 1024 < 128e6, (before, after)


def test_float32_axes_sweep_in_float32():
    ds = rj.sweep(poly, {"a": A.astype(np.float32), "b": B.astype(np.float32)}, progress=False)
    assert ds["s"].dtype == np.float32 and ds["a"].dtype == np.float32
    ok = ds["result"].values == 0
    aa, bb = np.meshgrid(A, B, indexing="ij")
    np.testing.assert_allclose(ds["s"].values[ok], (aa + 2 * bb)[ok], rtol=2e-7)
