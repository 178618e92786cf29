"""The steady-flow atlas against the paper's section 3.2 statements, with the corrected energy balance."""
import math

import numpy as np
import pytest

from granslepc.flows import atlas, baseflow, guesses, inverse
from granslepc.physics.model import Material

NU_WALLS = (0.002, 0.55, 9)   # log-spaced wall densities: the top of the range is reached by dilute flows
# where the phi = 0.25 and 0.35 flows exist (a scan of 14-34 degrees x 0.2-0.59: run/paper/parameter-influence)
DENSE = atlas.Grid(tuple(np.linspace(25.0, 29.0, 5)), tuple(np.linspace(0.4, 0.59, 5)))
RTOL = 1e-6   # h, nubar to ~1e-6: ample for statements made to a degree


def existence(theta_range, n_theta, **material):
    a = atlas.compute(Material(**material), atlas.Grid.spaced(theta_range, n_theta, NU_WALLS[:2], NU_WALLS[2]),
                      rtol=RTOL)
    return a, a.existence


@pytest.fixture(scope="module")
def reference():
    """e = 0.6, phi = 0.05, the paper's reference case."""
    return existence((11.0, 25.0), 8, e=0.6, phi=0.05)


@pytest.mark.slow
def test_existence_range_e06_phi005(reference):
    """Paper: 14 to 23 degrees (above 23 the thickness diverges). Within figure 2's window (h <= 30) the top
    is lower: the inverse map finds 22.73 at h = 30 (docs/inverse-map.md); the atlas's value with h_max is a lower
    bound (docs/paper-typos.md)."""
    a, ex = reference
    assert ex["bracketed"]
    assert abs(ex["theta_min_deg"] - 14.0) <= 1.0 and abs(ex["theta_max_deg"] - 23.0) <= 1.0, ex
    assert not np.isclose(ex["theta_max_deg"], a.grid.theta_deg).any()  # located between rows
    window = atlas.existence_range(a.material, a.grid, a.status, a.table, h_max=30.0, rtol=RTOL)
    assert 21.0 <= window["theta_max_deg"] <= 22.8 and window["theta_max_deg"] < ex["theta_max_deg"], window
    assert a.inverted.any() and not a.failures


@pytest.mark.slow
def test_existence_range_e08(reference):
    """Paper: 11 to 18 degrees for e = 0.8: a higher e lowers the angles. The top agrees (within 1.5 degrees,
    reached at the most dilute wall density of the grid); the bottom, reached by dense flows at nu0(0) = 0.55,
    lies about 2 degrees below the paper's 11 (docs/paper-typos.md, atlas)."""
    _, ex = existence((8.0, 21.5), 8, e=0.8, phi=0.05)
    _, ref = reference
    assert ex["bracketed"]
    assert abs(ex["theta_max_deg"] - 18.0) <= 1.5, ex
    assert ex["theta_min_deg"] < 10.5, ex
    assert ex["theta_max_deg"] < ref["theta_max_deg"] - 3 and ex["theta_min_deg"] < ref["theta_min_deg"] - 3


@pytest.mark.slow
def test_maximum_angle_phi015():
    """Paper: the maximum angle rises from about 23 to about 32 degrees when phi goes from 0.05 to 0.15.
    The maximum lies between grid columns, so it is also maximised over nu0(0): no wall density between the
    neighbouring columns gives a higher end angle (each located by the same bisection)."""
    a, ex = existence((26.0, 36.0), 6, e=0.6, phi=0.15)
    assert ex["theta_max_bracketed"] and not ex["theta_max_at_grid_edge"]
    assert abs(ex["theta_max_deg"] - 32.0) <= 1.0, ex
    nu, theta = np.asarray(a.grid.nu_wall), np.asarray(a.grid.theta_deg)
    j = int(np.argmin(abs(nu - ex["theta_max_nu_wall"])))
    i = int(np.nonzero((a.status == 0).any(axis=1))[0][-1])
    for nu_probe in np.geomspace(nu[max(j - 1, 0)], nu[j + 1], 4)[1:-1]:
        probe = atlas._range_end(a.material, (theta[i], theta[i + 1], nu_probe, None), RTOL, math.inf, 0.01)
        assert probe <= ex["theta_max_deg"] + 0.01, (nu_probe, probe, ex)


@pytest.mark.slow
def test_printed_tan_theta_leaves_no_flow_in_figure_2():
    """With the printed tan(theta) of eq 3.5 (paper_typos eq0:T0) in place of tan^2(theta), no steady flow of
    figure 2's window (3 <= h <= 30, nubar >= 0.05) exists at 15-22 degrees, where the corrected equations
    have them (figure 2 puts theta = 15-22 lines across that window); so the paper's own computation cannot
    have carried that typo. (Under the typo, flows exist only below 14.5 degrees with dense walls, and as
    very dilute flows, nubar < 0.015, at 18-20.5 degrees: docs/paper-typos.md.)"""
    grid = atlas.Grid.spaced((15.0, 22.0), 8, (0.01, 0.4), 6)

    def window(material):
        a = atlas.compute(material, grid, rtol=RTOL, roots=False)
        h, nubar = a.table["h"], a.table["nubar"]
        return np.sum((a.status == 0) & (h >= 3) & (h <= 30) & (nubar >= 0.05))

    assert window(Material()) >= 3
    assert window(Material(paper_typos=("eq0:T0",))) == 0


@pytest.mark.slow
@pytest.mark.parametrize("phi", [0.35, 0.25])
def test_inverted_profiles_vanish_above_phi_03(phi):
    """Paper: no inverted density profile for phi > 0.3; below, inverted ones exist. With the corrected
    equations, phi = 0.35 still has inverted profiles, but only for near-packing walls and only just: the
    density maximum exceeds nu0(0) by less than 1e-4 (at most 3.9e-5 on a 0.5-degree grid of 24-29.5 degrees x
    nu0(0) 0.3-0.599), against up to 17 % at phi = 0.25 (docs/paper-typos.md). At these phi steady flows
    exist only for dense walls, hence the grid."""
    a = atlas.compute(Material(e=0.6, phi=phi), DENSE, rtol=RTOL, roots=False)
    assert (a.status == 0).any()
    excess = np.where(a.inverted, a.table["nu_max"] / np.asarray(DENSE.nu_wall)[None, :] - 1.0, 0.0)
    if phi > 0.3:
        assert excess.max() < 1e-3, excess.max()
    else:
        assert excess.max() > 0.05, excess.max()


def test_bad_points_are_recorded_not_raised():
    """Rows far above and below the existence range: every point gets a reason, none a number."""
    a = atlas.compute(Material(), atlas.Grid((5.0, 45.0), (0.01, 0.3)), roots=False)
    assert (a.status != 0).all() and np.isnan(a.table["h"]).all()
    assert {atlas.STATUS[s] for s in a.status.ravel()} <= {"thin", "escape", "collapse", "thick", "no_decay"}


@pytest.mark.slow
def test_boundary_flows_have_a_flat_wall_density():
    a = atlas.compute(Material(), atlas.Grid.spaced((17.0, 20.0), 3, (0.02, 0.5), 8))
    assert a.boundary, "the rows 17-20 degrees cross the inverted boundary"
    for theta, nu_wall, h, nubar in a.boundary:
        flow = atlas._solve(Material(), theta, nu_wall, None, atlas.RTOL)[1]
        assert abs(flow.dnu_wall) < 1e-5 and flow.h == pytest.approx(h, rel=1e-6)


@pytest.mark.parametrize("h, nubar", [pytest.param(1.5, 0.02, marks=pytest.mark.slow), (1.5, 0.4), (30.0, 0.02),
                                     pytest.param(10.0, 0.2, marks=pytest.mark.slow)])
def test_inverse_map_from_atlas_guess_round_trips(h, nubar):
    """(h, nubar) -> (theta, nu0(0)) with no user guess: three corners and the centre of the paper's rectangle
    (h 1..30, nubar 0.02..0.4). The fourth corner, (30, 0.4), lies beyond the dense thick flows' edge and takes
    about 160 s to be reported; run/paper/inverse_rectangle.py sweeps all 8 x 9 points (docs/inverse-map.md)."""
    flow = inverse.solve(Material(), h, nubar, tol=1e-8)
    assert flow.h == pytest.approx(h, rel=1e-8) and flow.nubar == pytest.approx(nubar, rel=1e-8)


def test_grid_validation():
    with pytest.raises(ValueError, match="n_theta"):
        atlas.Grid.spaced((10, 20), 1, (0.01, 0.5), 4)
    with pytest.raises(ValueError, match="theta grid"):
        atlas.Grid((30.0, 20.0), (0.1, 0.2))
    with pytest.raises(ValueError, match="h_max"):
        atlas.compute(Material(), atlas.Grid((20.0, 21.0), (0.1, 0.2)), h_max=0.5)


@pytest.mark.parametrize("material", [Material(), Material(e=0.8, phi=0.12)])
def test_guess_table_is_shipped_for_the_paper_materials(monkeypatch, material):
    """The inverse map's guess table of the paper's materials comes with the package: nothing is computed."""
    def must_not_compute(m):
        raise AssertionError("the shipped guess table was not used")
    monkeypatch.setattr(guesses, "_atlas_table", must_not_compute)
    guesses.guess_table.cache_clear()
    table = guesses.guess_table(material)
    guesses.guess_table.cache_clear()
    assert (table.status == 0).sum() > 50 and np.isfinite(table.table["h"][table.status == 0]).all()


def test_guess_table_of_another_material_is_cached(tmp_path, monkeypatch):
    """A material without a shipped table: computed once, written to the cache directory, read back from it."""
    monkeypatch.setenv("GRANSLEPC_CACHE_DIR", str(tmp_path))
    material = Material(e=0.7)
    grid = atlas.Grid.spaced((19.0, 21.0), 3, (0.05, 0.2), 3)
    calls = []

    def small_table(m):
        calls.append(m)
        a = atlas.compute(m, grid, roots=False)
        return guesses.GuessTable(m, grid, a.status, {q: a.table[q] for q in guesses.GUESS_QUANTITIES})
    monkeypatch.setattr(guesses, "_atlas_table", small_table)
    for _ in range(2):
        guesses.guess_table.cache_clear()
        table = guesses.guess_table(material)
    guesses.guess_table.cache_clear()
    assert len(calls) == 1 and len(list(tmp_path.glob("guess-*.npz"))) == 1
    assert table.grid == grid and (table.status == 0).any()


@pytest.mark.parametrize("theta, nu_wall", [(21.27094330197979, 0.06148000864613681),   # B (a half cell)
                                            (20.477163411318703, 0.10839567821185052), (15.0, 0.4)])
def test_direct_flow_shot_from_the_table_slip_guess_is_the_same_flow(theta, nu_wall):
    """A direct flow shot from the guess table's slip velocity (what the CLI and granslepc.flow do) is the flow
    found from the bottom of the slip-velocity range, with fewer shots."""
    material = Material()
    guess = guesses.slip_guess(material, theta, nu_wall)
    assert guess is not None and guess == pytest.approx(baseflow.solve(material, theta, nu_wall).u_slip, rel=0.05)
    shots = []
    original = baseflow._shoot

    def counted(*args, **kwargs):
        shots.append(args[3])
        return original(*args, **kwargs)
    fresh, guessed = [], []
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(baseflow, "_shoot", counted)
        for u_guess, out in ((None, fresh), (guess, guessed)):
            shots.clear()
            out.append((baseflow.solve(material, theta, nu_wall, u_guess=u_guess), len(shots)))
    (a, n_fresh), (b, n_guessed) = fresh[0], guessed[0]
    for name in ("u_slip", "h", "nubar"):
        assert getattr(b, name) == pytest.approx(getattr(a, name), rel=1e-11)
    assert n_guessed < n_fresh


def test_no_slip_guess_without_a_stored_table(monkeypatch):
    """A material without a shipped or cached table: no guess, and no table is computed for it."""
    monkeypatch.setattr(guesses, "_atlas_table", lambda m: pytest.fail("a guess table was computed"))
    monkeypatch.setenv("GRANSLEPC_CACHE_DIR", "/nonexistent-granslepc-cache")
    assert guesses.slip_guess(Material(e=0.7), 20.0, 0.1) is None
    assert guesses.slip_guess(Material(), 89.0, 0.1) is None   # outside the table
