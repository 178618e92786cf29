"""The pencil's equilibration (numerics.equilibration) and the dense solves that use it: a pencil whose rows
and columns span 16 orders of magnitude, with a known spectrum."""
import numpy as np
import scipy.linalg
import scipy.sparse as sps

from granslepc.numerics import eigensolvers, equilibration

M, SINGULAR = 60, 10   # unknowns; B's zero rows (infinite eigenvalues, as the boundary rows give)


def _pencils():
    """(A0, B0) with a known finite spectrum, and (A, B) = D_l (A0, B0) D_r with D_l, D_r spread over 1e-8..1e8."""
    rng = np.random.default_rng(1)
    A0 = rng.standard_normal((M, M))
    B0 = np.diag(np.r_[rng.uniform(0.5, 2.0, M - SINGULAR), np.zeros(SINGULAR)])
    B0[:M - SINGULAR] += 0.1 * rng.standard_normal((M - SINGULAR, M))
    left, right = 10.0 ** rng.uniform(-8, 8, M), 10.0 ** rng.uniform(-8, 8, M)
    return A0, B0, left[:, None] * A0 * right, left[:, None] * B0 * right, right


def _finite(w):
    return w[np.isfinite(w) & (np.abs(w) < eigensolvers.MAX_ABS)]


def _worst(values, reference):
    return max(np.min(np.abs(values - s)) / abs(s) for s in reference)


def test_the_scalings_are_powers_of_two_that_balance_every_row_and_column():
    """Every row and column of the equilibrated |A| + |B| has its largest entry within a factor 2 of 1 (measured
    0.55 to 1.8), dense or sparse input alike."""
    _, _, A, B, _ = _pencils()
    for pair in ((A, B), (sps.csr_matrix(A), sps.csr_matrix(B))):
        r, c = equilibration.ruiz(*pair)
        assert np.all(np.log2(r) % 1 == 0) and np.all(np.log2(c) % 1 == 0)
        scaled = np.abs(A * r[:, None] * c) + np.abs(B * r[:, None] * c)
        for largest in (scaled.max(axis=1), scaled.max(axis=0)):
            assert 0.5 < largest.min() and largest.max() < 2.0, (largest.min(), largest.max())


def test_dense_solves_of_a_badly_scaled_pencil_give_its_eigenpairs():
    """QZ on the scaled pencil as it is keeps 37 of the 50 finite eigenvalues, the worst off by 86 %; solve_dense
    (equilibrated) gives all 50 to 1e-13 (measured 7e-15), its eigenvectors those of the pencil (A, B) (their
    residual in (A0, B0) below 1e-12), and so does its shift-and-invert near one of them."""
    A0, B0, A, B, right = _pencils()
    reference = _finite(scipy.linalg.eigvals(A0, B0))
    assert reference.size == M - SINGULAR
    plain = _finite(scipy.linalg.eigvals(A, B))
    assert plain.size < reference.size or _worst(plain, reference) > 1e-3
    pairs = eigensolvers.solve_dense(A, B)
    assert pairs.values.size == reference.size and _worst(pairs.values, reference) < 1e-13
    for near in (None, reference[3] + 1e-3):
        pairs = eigensolvers.solve_dense(A, B, near=near, nev=1) if near is not None else pairs
        for sigma, v in zip(pairs.values, pairs.vectors.T):
            x = right * v    # (A, B) = D_l (A0, B0) D_r: x of (A0, B0) is D_r v
            assert np.linalg.norm(A0 @ x - sigma * (B0 @ x)) < 1e-12 * np.linalg.norm(x), sigma
    assert abs(pairs.values[0] - reference[3]) < 1e-13 * abs(reference[3])


def test_the_dense_shift_and_invert_repeats_itself_whatever_was_solved_before():
    """The same pencil and target give the same eigenpairs to the last bit after another pencil's solve
    (eigensolvers.start_vector; ARPACK's own start vector carries its generator's state over between calls)."""
    _, _, A, B, _ = _pencils()
    A1, B1 = A[:40, :40] + np.eye(40), B[:40, :40]
    first = eigensolvers.solve_dense(A, B, near=0.3 + 0.2j, nev=3)
    eigensolvers.solve_dense(A1, B1, near=0.1, nev=2)
    again = eigensolvers.solve_dense(A, B, near=0.3 + 0.2j, nev=3)
    assert np.array_equal(first.values, again.values) and np.array_equal(first.vectors, again.vectors)
