"""The cached generated code equals a fresh symbolic derivation, and the cache is keyed by the equations."""
import numpy as np
import pytest
import sympy as sp

from granslepc.physics import codegen, linearization as lin


@pytest.mark.parametrize("real", [True, False])
def test_cached_operator_equals_fresh_derivation(tmp_path, monkeypatch, real):
    monkeypatch.setenv("GRANSLEPC_CACHE_DIR", str(tmp_path))
    lin._numeric_operator.cache_clear()
    fn, keys, shapes, _ = lin.numeric_operator(real)          # derives and writes the cache
    assert len(list(tmp_path.glob(f"operator-{codegen.equations_hash()}-*.py"))) == 1
    lin._numeric_operator.cache_clear()
    cached, cached_keys, cached_shapes, _ = lin.numeric_operator(real)   # loads it
    lin._numeric_operator.cache_clear()
    assert cached_keys == keys and cached_shapes == shapes
    mats = lin.operator_matrices(real)
    fresh = sp.lambdify(lin.STATE + lin.F_SYMBOLS + lin.PARAMETERS,
                        [lin.to_symbols(mats[name][i, j]) for name, i, j in keys], modules="numpy")
    rng = np.random.default_rng(1)
    args = list(rng.uniform(0.1, 2.0, len(lin.STATE + lin.F_SYMBOLS + lin.PARAMETERS)))
    np.testing.assert_allclose(np.array(cached(*args), dtype=complex), np.array(fresh(*args), dtype=complex),
                               rtol=1e-12, atol=1e-12)


def test_cache_is_read_not_derived_and_keyed_by_the_equations(tmp_path, monkeypatch):
    monkeypatch.setenv("GRANSLEPC_CACHE_DIR", str(tmp_path))
    x = sp.Symbol("x")
    fn, meta = codegen.compiled("probe", ("v",), lambda: ((x,), [sp.sqrt(x) + 1], {"n": 1}))
    assert fn(4.0) == [3.0] and meta == {"n": 1}

    def must_not_derive():
        raise AssertionError("derived again although cached")
    assert codegen.compiled("probe", ("v",), must_not_derive)[0](9.0) == [4.0]
    monkeypatch.setattr(codegen, "equations_hash", lambda: "changed-equations")
    fn, _ = codegen.compiled("probe", ("v",), lambda: ((x,), [2 * x], None))
    assert fn(4.0) == [8.0]   # another hash: derived afresh, not the stale file
    assert len(list(tmp_path.glob("probe-*.py"))) == 2
