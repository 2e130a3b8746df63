"""Host data reaches the device without compiling (rotjax/_core/_host.py: ``to_device``).

In JAX 0.10, ``jnp.asarray`` of a NumPy array or a Python number, a dtype conversion or an index
of a concrete array compiles a small XLA program for every new shape and dtype, which every
process pays again. rotjax's host code converts in NumPy instead; these tests check that it gets
the very array ``jnp.asarray`` gives, and that an entry point's first call on new shapes compiles
only rotjax's own programs."""

import contextlib
import logging

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import rotjax as rj
from rotjax._core._host import first, to_device

# (input, dtype): host data of every kind rotjax converts, and device arrays (returned as they are
# or converted as jnp.asarray converts them)
CASES = {
    "python float": (1.5, None),
    "python int": (3, None),
    "python bool": (True, None),
    "python complex": (1 + 2j, None),
    "python float to float32": (1.5, jnp.float32),
    "int to float": (3, jnp.float64),
    "numpy float64 scalar": (np.float64(2.5), None),
    "numpy float32 scalar": (np.float32(2.5), None),
    "numpy float32 array": (np.linspace(0.0, 1.0, 7, dtype=np.float32), None),
    "numpy int array to float": (np.arange(5), jnp.float64),
    "numpy complex array": (np.array([1 + 1j, 2 - 1j]), None),
    "numpy bool array": (np.array([True, False, True]), None),
    "numpy 0-d array": (np.array(4.0), None),
    "numpy float64 to float32": (np.ones((3, 2)), jnp.float32),
    "list of floats": ([1.0, 2.0, 3.0], None),
    "list of ints": ([1, 2], None),
    "nested list to float32": ([[1, 2], [3, 4]], jnp.float32),
    "jax array": (jnp.arange(3.0), None),
    "jax array, same dtype": (jnp.arange(3.0), jnp.float64),
    "jax array to float32": (jnp.arange(3.0), jnp.float32),
    "weak jax scalar made strong": (jnp.asarray(2.0), jnp.float64),
}


@pytest.mark.parametrize("name", list(CASES))
def test_to_device_gives_what_jnp_asarray_gives(name):
    x, dtype = CASES[name]
    got, want = to_device(x, dtype), jnp.asarray(x, dtype)
    assert isinstance(got, jax.Array)
    assert (got.shape, got.dtype, got.weak_type) == (want.shape, want.dtype, want.weak_type), name
    np.testing.assert_array_equal(np.asarray(got), np.asarray(want))


@contextlib.contextmanager
def _compiled_programs():
    """The names of the programs XLA compiles inside the block (JAX's compile log)."""
    names = []

    class Grab(logging.Handler):
        def emit(self, record):
            msg = record.getMessage()
            if msg.startswith("Finished XLA compilation of "):
                names.append(msg.split("Finished XLA compilation of ")[1].split(" in ")[0])

    logger, handler = logging.getLogger("jax"), Grab(level=logging.DEBUG)
    old_level = logger.level
    logger.addHandler(handler)
    logger.setLevel(logging.DEBUG)
    try:
        with jax.log_compiles(True):
            yield names
    finally:
        logger.removeHandler(handler)
        logger.setLevel(old_level)


def test_host_data_of_new_shapes_compiles_nothing():
    # shapes no other test uses, so that nothing is compiled for them already
    inputs = [np.linspace(0.0, 1.0, 23), np.ones((3, 29)), [0.5] * 31, 1.25, np.arange(37)]
    with _compiled_programs() as names:
        out = [to_device(x) for x in inputs] + [to_device(np.ones((41, 2)), jnp.float32),
                                                 first(to_device(np.arange(43.0)))]
    assert names == [], names
    assert float(out[-1]) == 0.0 and out[-2].dtype == jnp.float32
    with _compiled_programs() as names:  # the log sees what it should: an eager op of a new shape
        jnp.asarray(np.ones(47)) + 1.0
    assert names, "the compile log caught nothing: the check above cannot fail"


def test_a_first_campbell_on_new_shapes_compiles_only_its_own_programs():
    """Model fields, the rates, the batched operators and the diagram's arrays: no eager
    operation is compiled, only the programs of rotjax's kernels. Two things run before the
    count: the model's own ``undeformed()`` (model code, JAX run eagerly: ``jnp.zeros`` of a new
    size compiles) and the once-per-process probe of rotjax's XLA options."""
    from rotjax._core._compile import compiler_options

    omegas = np.linspace(0.0, 1.5, 13)  # 13 rates and 7 links: shapes no other test uses
    compiler_options()
    rj.models.PlanarChain(7).undeformed()
    with _compiled_programs() as names:
        chain = rj.models.PlanarChain(7, l=0.3, m=0.2, k=0.5)
        cd = rj.campbell(chain, omegas, kind="undeformed", n_modes=None)
    eager = [n for n in names if n.removeprefix("jit(").removesuffix(")") in
             ("stage", "convert_element_type", "dynamic_slice", "squeeze", "broadcast_in_dim", "slice")]
    assert names and eager == [], names
    assert cd.frequencies.shape == (13, 7) and bool(jnp.all(jnp.isfinite(cd.frequencies)))
