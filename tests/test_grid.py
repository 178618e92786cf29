"""The adapted grid (grid.AdaptedMap, domain.Setup(grid='adapted')): the map itself, and the eigenvalues
it gives at point B and at thick dense flows (sharp free surface) against the Malik map."""
import json
import subprocess
import sys

import numpy as np
import pytest

from conftest import POINT_B, flow
from granslepc.errors import InputError
from granslepc.numerics import eigensolvers, grid
from granslepc.settings import Settings
from granslepc.stability import domain, spectrum
from granslepc.stability.problem import StabilityProblem

SIGMA_B = 0.0589805999857 + 0.0716660664630j   # point B, k 0.2 (known to 1e-10)
H30 = (22.642116034424763, 0.014208774017181978)    # h 30, nubar 0.1 (inverse.solve)
H16 = (21.984196640751794, 0.04032971212099576)     # h 16, nubar 0.3: T0 ~ 0.002 at the surface
H16_DENSE = (21.642059766907078, 0.05728961157557803)   # h 16, nubar 0.4: T0 4e-5 at the surface (inverse.solve)
H16_SHARP = (21.332752776413773, 0.07420577119568643)   # h 16, nubar 0.45: nu0 e-folds in 5e-6 d at the surface
H21_SHARP = (21.977478020826833, 0.04284884059807523)   # h 21, nubar 0.4: ... in 9e-7 d


def layered(z_max=80.0, z_h=16.0, share=0.5):
    """A map for two sharp layers (tanh steps of widths 0.01 and 0.5 at z 15 and 3, variations 3 and 1)."""
    z = np.union1d(np.linspace(0, z_max, 8001), 15 + np.linspace(-0.2, 0.2, 2001))
    cumulative = 3 * (1 + np.tanh((z - 15) / 0.01)) / 2 + (1 + np.tanh((z - 3) / 0.5)) / 2
    return grid.AdaptedMap.of(z_max, z_h, z, cumulative, share)


def test_map_is_monotone_from_0_to_z_max_with_exact_derivatives():
    m = layered()
    s = np.linspace(-1, 1, 2001)
    z, dz, d2z = m(s)
    assert z[0] == 0.0 and z[-1] == m.z_max and np.all(np.diff(z) > 0) and np.all(dz > 0)
    eps = 1e-5
    inner = np.linspace(-1 + 2 * eps, 1 - 2 * eps, 3001)
    (zp, dzp, _), (zm, dzm, _), (_, dz0, d2z0) = m(inner + eps), m(inner - eps), m(inner)
    assert np.max(np.abs((zp - zm) / (2 * eps) - dz0) / dz0) < 1e-6
    assert np.max(np.abs((dzp - dzm) / (2 * eps) - d2z0)) < 1e-6 * np.max(np.abs(d2z0))


def test_point_density_follows_the_monitor():
    m = layered()
    n = 2001
    z = m(np.linspace(-1, 1, n))[0]
    c = m.density(z)[0]
    assert np.max(np.abs(c - np.arange(n) / (n - 1))) < 1e-12     # equidistributed: node i at C = i / (n - 1)
    malik = grid.MalikMap(m.z_max, m.z_h)(np.linspace(-1, 1, n))[0]
    count = lambda nodes, lo, hi: np.count_nonzero((nodes > lo) & (nodes < hi))
    # the 16 clusters sit at the monitor's quantiles: 12 in the sharp layer (3/4 of the variation), 4 in the soft
    assert count(m.centres, 14.97, 15.03) == 12 and count(m.centres, 2, 4) == 4
    assert count(z, 14.98, 15.02) > 100 * count(malik, 14.98, 15.02) > 0 and count(z, 2, 4) > count(malik, 2, 4)
    no_share = layered(share=0.0)(np.linspace(-1, 1, n))[0]
    assert np.allclose(no_share, malik, rtol=1e-12, atol=1e-12)


def test_cores_do_not_widen_with_the_domain():
    """The same monitor on [0, 80] and on [0, 8000] (a long wave's z_max = 15 / k): the same clusters, as narrow
    as the sharp layer's quantiles (the cores' floor scales with z_h, not z_max: 1e-6 z_max would be 8e-3)."""
    z = np.union1d(np.linspace(0, 40.0, 4001), 15 + np.linspace(-0.2, 0.2, 2001))
    cumulative = 3 * (1 + np.tanh((z - 15) / 0.01)) / 2 + (1 + np.tanh((z - 3) / 0.5)) / 2
    short, long = (grid.AdaptedMap.of(z_max, 16.0, np.append(z, z_max), np.append(cumulative, cumulative[-1]))
                   for z_max in (80.0, 8000.0))
    assert np.array_equal(short.centres, long.centres) and np.array_equal(short.widths, long.widths)
    assert np.max(long.widths[np.abs(long.centres - 15) < 0.012]) < 0.005     # 10 cores, in a layer 0.01 wide


@pytest.mark.parametrize("bad", [dict(share=1.0), dict(cumulative=np.zeros(11)), dict(z=np.linspace(0, 5, 11))])
def test_bad_monitor_or_share_is_refused(bad):
    args = dict(z=np.linspace(0, 10, 11), cumulative=np.arange(11.0), share=0.5) | bad
    with pytest.raises(InputError):
        grid.AdaptedMap.of(10.0, 2.0, args["z"], args["cumulative"], args["share"])


def test_setup_refuses_an_unknown_grid():
    with pytest.raises(InputError, match="grid"):
        domain.Setup.of(StabilityProblem(flow(*POINT_B), 0.2), "fd", 8, None, None, "uniform")


def test_point_b_on_the_adapted_grid(is_real):
    s = spectrum.compute(StabilityProblem(flow(*POINT_B), 0.2, real=is_real), nev=1, near=[SIGMA_B * (1 + 1e-4)],
                         settings=Settings(grid="adapted"))
    assert s.info["grid"] == "adapted" and s.disc.describe()["grid"] == "adapted"
    assert s.modes[0].physical and abs(s.modes[0].sigma - SIGMA_B) < 1e-8


def sigmas(theta_nu, target, ns, kind, k=0.2):
    setup = domain.Setup.of(StabilityProblem(flow(*theta_nu), k, real=True), "fd", 8, None, None, kind)
    out = []
    for n in ns:
        _, A, B, _ = setup.matrices(n)
        values = eigensolvers.solve_sparse(A, B, 5, target=target, nev=1).values
        out.append(complex(values[np.argmin(np.abs(values - target))]))
    return np.array(out)


def test_thick_dense_flow_adapted_beats_malik():
    """h 30, nubar 0.1, k 0.2: the mode near -0.0546 + 0.4219i; reference: the adapted grid at n 1000."""
    target = -0.054624 + 0.421938j
    adapted = sigmas(H30, target, (450, 1000), "adapted")
    malik = sigmas(H30, target, (450,), "malik")
    error = abs(adapted[0] - adapted[1])
    assert abs(malik[0] - adapted[1]) > 100 * error and error < 1e-8


@pytest.mark.slow
def test_dense_flow_converges_at_the_design_order_on_the_adapted_grid():
    """h 16, nubar 0.3, k 0.2 (surface e-folding length 0.002 d): FD order 8 on the adapted grid converges at
    close to its order, while the Malik grid's eigenvalue still wanders by 1e-2 at n 1500."""
    ns = np.array([450, 675, 1000, 1500])
    adapted = sigmas(H16, -0.0506 + 0.0901j, ns, "adapted")
    steps = np.abs(np.diff(adapted))
    orders = np.log(steps[:-1] / steps[1:]) / np.log(ns[2:] / ns[1:-1])
    assert np.all((orders > 6.5) & (orders < 9.5)) and steps[-1] < 1e-8
    malik = sigmas(H16, adapted[-1], ns[-1:], "malik")
    assert abs(malik[0] - adapted[-1]) > 1e5 * steps[-1]


def test_long_wave_at_a_sharp_free_surface_converges_at_the_design_order():
    """h 16, nubar 0.4, k 0.02 (surface e-folding length of nu0 5e-5 d, z_max = 15 / k = 750): FD order 8
    converges at its order from n 1350 and passes the default target 1e-8 |sigma| by n 4557. When the cores'
    floor grew with z_max (7.5e-4 d, wider than the surface's clusters) it was pre-asymptotic to n 4557
    (steps 8e-4, 2e-4, 9e-6, 8e-8) and reached the target only near n 15000."""
    ns = np.array([1350, 2025, 3038, 4557])
    adapted = sigmas(H16_DENSE, -0.0173310 + 0.0606891j, ns, "adapted", k=0.02)
    steps = np.abs(np.diff(adapted))
    orders = np.log(steps[:-1] / steps[1:]) / np.log(ns[2:] / ns[1:-1])
    assert np.all((orders > 7) & (orders < 9.5)) and steps[-1] < 2e-10


def shortest_e_folding(theta_nu) -> float:
    """min over z of nu0 / |nu0'| where nu0 > 1e-3 max nu0, by differences on 2e6 points across the surface."""
    f = flow(*theta_nu)
    z = f.h + np.linspace(-2e-3, 2e-3, 2_000_001)
    nu = f.profiles(z)["nu0"]
    rate = np.abs(np.diff(np.log(nu)) / np.diff(z))
    return 1 / np.max(rate[np.sqrt(nu[1:] * nu[:-1]) > 1e-3 * f.nu_max])


@pytest.mark.parametrize("theta_nu, k", [(H16_SHARP, 0.0251), (H21_SHARP, 0.1)])
def test_cores_resolve_the_sharpest_free_surfaces(theta_nu, k):
    """The map is resampled on its own points until it settles: its narrowest cores come within 3 e-folding
    lengths of nu0 at the surface (measured 2.1 and 2.4). With two samplings and a floor of 1e-6 z_h they were
    16 and 160 e-folding lengths wide (8.2e-5 d at h 16 and 1.4e-4 d at h 21)."""
    setup = domain.Setup.of(StabilityProblem(flow(*theta_nu), k, real=True), "fd", 8, None, None, "adapted")
    assert setup.mapping.widths.min() < 3 * shortest_e_folding(theta_nu)


def test_sharpest_free_surfaces_converge_at_the_design_order():
    """h 16, nubar 0.45, k 0.0251 (the mode -0.0728386 + 0.5635420 i) and h 21, nubar 0.4, k 0.1 (-0.5585605 +
    0.4180646 i), FD order 8: at h 16 the steps fall at order 8 from n 1350 (1.1e-6, 3.9e-8, 1.7e-9 at n 2025, 3038,
    4557; on the unsettled map 1.0e-2, 4.6e-3, 5.7e-4), at h 21 to 5e-10 by n 4557 (4.5e-5 before: the mode was
    `unresolved` by the default run)."""
    ns = np.array([1350, 2025, 3038, 4557])
    steps = np.abs(np.diff(sigmas(H16_SHARP, -0.0728386 + 0.5635420j, ns, "adapted", k=0.0251)))
    orders = np.log(steps[:-1] / steps[1:]) / np.log(ns[2:] / ns[1:-1])
    assert np.all((orders > 7) & (orders < 9.5)) and steps[-1] < 3e-9
    h21 = sigmas(H21_SHARP, -0.5585605 + 0.4180646j, ns[-2:], "adapted", k=0.1)
    assert abs(h21[1] - h21[0]) < 1e-9


def test_cli_grid_option(tmp_path):
    r = subprocess.run([sys.executable, "-m", "granslepc", "spectrum", "--theta", str(POINT_B[0]), "--nu-wall",
                        str(POINT_B[1]), "--k", "0.2", "--n", "300", "--nev", "1", "--near", str(SIGMA_B),
                        "--grid", "adapted", "--json"], cwd=tmp_path, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    res = json.loads(r.stdout)
    assert res["grid"] == "adapted"
    lead = res["eigenvalues"][0]
    assert abs(complex(lead["re"], lead["im"]) - SIGMA_B) < 1e-8
