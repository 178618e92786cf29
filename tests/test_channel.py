"""Channels of finite width with frictionless sidewalls (issue 25, items 2-3 for --sidewalls slip): the operator
by powers of i k, and the 2-D (y, z) spectrum, which must hold the plane's 1-D eigenvalues at k = m pi / W
(modes cos(m pi y / W)) although it discretizes y and knows nothing of that structure."""
import json
import math

import numpy as np
import pytest

from granslepc import parallel, ranges
from granslepc.errors import InputError
from granslepc.numerics import eigensolvers, tensor_product
from granslepc.physics import transverse
from granslepc.settings import Settings
from granslepc.stability import channel, domain, eigenfunctions
from granslepc.stability.problem import V, StabilityProblem

from conftest import POINT_B, assert_conventions, flow
from test_cli import run

WIDTH = 5 * math.pi      # m = 1: k = 0.2, m = 2: k = 0.4
B_MODE = 0.0589806 + 0.0716661j   # the plane's mode at point B, k = 0.2
N_Z = 100


@pytest.mark.parametrize("kx", [0.0, 0.3])
def test_the_powers_of_ik_sum_to_the_operator(kx):
    base = flow(*POINT_B)
    z = np.linspace(0.0, 40.0, 7)
    state = base.state(z)
    powers = transverse.evaluate_powers(state, base.material, StabilityProblem(base, 1.0, kx, real=False)._params())
    assert all(powers[name].shape[0] == transverse.DEGREE + 1 for name in transverse.MATRICES)
    for k in (0.1, 0.7, 2.3):
        ref = StabilityProblem(base, k, kx, real=False)._coefficients_at(state)
        for name in transverse.MATRICES:
            total = sum((1j * k) ** p * powers[name][p] for p in range(transverse.DEGREE + 1))
            assert np.abs(total - ref[name]).max() <= 1e-13 * np.abs(ref[name]).max(), name
    if kx == 0:   # v enters through d/dy only: the 2-D operator is real
        assert all(np.abs(v.imag).max() == 0 for v in powers.values())


def test_decay_operator_is_kappa_on_the_sidewall_modes():
    """sqrt(kx^2 - d2/dy2) maps cos(m pi y / W) (Neumann) and sin (Dirichlet) to sqrt(kx^2 + (m pi / W)^2) times
    themselves, to the Chebyshev interpolation error."""
    trans = tensor_product.transverse(24, WIDTH)
    inner = trans.y[1:-1]
    for kind, shape in (("neumann", np.cos), ("dirichlet", np.sin)):
        for m in (1, 2):
            mode = shape(m * np.pi * inner / WIDTH)
            K = tensor_product.decay_operator(trans, kind, 0.1)
            assert np.abs(K @ mode - math.hypot(0.1, m * np.pi / WIDTH) * mode).max() < 1e-9


@pytest.fixture(scope="module")
def point_b():
    problem = channel.ChannelProblem(flow(*POINT_B), WIDTH)
    zsetup = channel.setup(problem, Settings(n=N_Z))
    planes, shapes = {}, {}
    for m in (1, 2):   # the 1-D problem on the same z grid, the same far field
        plane = domain.Setup(problem.plane(m), zsetup.method, zsetup.order, zsetup.z_max, zsetup.z_h, zsetup.grid)
        disc, A, B, col_scale = plane.matrices(N_Z)
        pairs = eigensolvers.solve_sparse(A, B, 5, B_MODE, 1)
        planes[m] = pairs.values[0]
        shapes[m] = (disc.z, eigenfunctions.fields_of(plane.problem, pairs.vectors[:, 0], col_scale))
    return problem, zsetup, planes, shapes


@pytest.fixture(scope="module")
def channel_b(point_b):
    """The two modes nearest the plane's at n_y 12, n_z 100, with the y and z points."""
    problem, zsetup, _, _ = point_b
    disc, trans = channel.grids(problem, zsetup, 12, N_Z)
    return (*channel.eigenpairs(problem, zsetup, 12, N_Z, B_MODE, 2), trans.y, disc.z)


def test_the_plane_modes_at_point_b(point_b):
    planes = point_b[2]
    assert abs(planes[1] - B_MODE) < 1e-6        # the 'paper' far field at z_max 75 is the exact one's mode
    assert abs(planes[2] - B_MODE) > 0.03       # m = 2 (k = 0.4) is another mode


def test_slip_channel_holds_the_plane_modes_at_k_m_pi_over_w(point_b, channel_b):
    planes = point_b[2]
    values, _, info, _, _ = channel_b
    assert info["unknowns"] == 5 * 12 * N_Z and info["nnz"] > 0
    for m in (1, 2):
        assert np.min(np.abs(values - planes[m])) < 1e-6, (m, values, planes[m])


def test_slip_modes_are_cos_m_pi_y_over_w_times_the_plane_eigenfunctions(point_b, channel_b):
    """nu, u, w, T = cos(m pi y / W) X^(z) and v = i sin(m pi y / W) v^(z) (the mirror pair exp(+-i k y) of the 1-D
    mode, v^ = i v~ of its real form), the 1-D eigenfunction on the same z grid: field by field to `tol` of its
    maximum at n_y 12, the Chebyshev interpolation of cos across (m = 1: 2e-4 at n_y 8, 1e-8 at 12, 7e-9 at 16;
    m = 2: 2e-5 at 12, measured). Both are normalised to max |velocity| = 1 (at a sidewall, where cos = +-1: the
    sign is either)."""
    _, _, planes, shapes = point_b
    values, modes, _, y, z = channel_b
    for m, tol in ((1, 1e-7), (2, 1e-4)):
        plane_z, X1 = shapes[m]
        assert np.array_equal(plane_z, z)
        assert_sidewall_mode(modes[np.argmin(np.abs(values - planes[m]))], X1, y, m, tol)


def assert_sidewall_mode(X, X1, y, m, tol):
    """X (5, n_y, n_z) is (cos, cos, i sin, cos, cos)(m pi y / W) times the 1-D fields X1 (5, n_z), up to a factor
    of modulus 1 (both normalised to max |velocity| = 1), each field to tol of its maximum."""
    assert X.shape == (5, y.size, X1.shape[1])
    c, s = np.cos(m * np.pi * y / WIDTH)[:, None], np.sin(m * np.pi * y / WIDTH)[:, None]
    expected = np.array([1j * s * X1[f] if f == V else c * X1[f] for f in range(5)])
    scale = np.vdot(expected, X) / np.vdot(expected, expected)
    assert abs(abs(scale) - 1) < tol, scale
    for f in range(5):
        assert np.abs(X[f] - scale * expected[f]).max() < tol * np.abs(X[f]).max(), (m, f)


def test_two_y_resolutions_converge_to_the_plane_mode(point_b):
    problem, zsetup, planes, _ = point_b
    errors = [np.min(np.abs(channel.eigenpairs(problem, zsetup, n_y, N_Z, planes[2], 1)[0] - planes[2]))
              for n_y in (8, 11)]
    assert errors[1] < errors[0] / 10


@pytest.mark.slow
def test_solve_gives_error_and_kind(point_b):
    """The error is the distance to the nearest eigenvalue at (n_y, n_z) / 1.5: the coarse z grid's (67 points)."""
    problem, zsetup, planes, _ = point_b
    result = channel.solve(problem, 12, N_Z, planes[1], 1, Settings(n=N_Z, sigma_tol=1e-3))
    modes, infos = result.modes, result.infos
    assert len(modes) == 1 and abs(modes[0].sigma - planes[1]) < 1e-6
    assert 1e-7 < modes[0].error < 1e-3 * abs(modes[0].sigma) and modes[0].kind == "physical"
    assert [(i["n_y"], i["n_z"]) for i in infos] == [(12, N_Z), (8, 67)]


@pytest.mark.scalar
def test_slip_channel_holds_the_oblique_plane_modes(complex_build):
    """kx = 0.05: the 2-D spectrum near the leading oblique mode (test_oblique: sigma shifted by about -i kx u0)
    holds the 1-D oblique modes at k = pi / W and 2 pi / W (complex, 'paper' far field, the same z grid), to
    1e-6, and their eigenfunctions are cos (sin for v) times the 1-D ones, as for kx = 0 (the mirror y -> -y
    holds for any kx); the complex build (the CLI picks it for --kx != 0)."""
    near = 0.06 - 1.9j
    problem = channel.ChannelProblem(flow(*POINT_B), WIDTH, kx=0.05)
    zsetup = channel.setup(problem, Settings(n=N_Z))
    values, modes, _ = channel.eigenpairs(problem, zsetup, 12, N_Z, near, 4)
    y = channel.grids(problem, zsetup, 12, N_Z)[1].y
    for m, tol in ((1, 1e-7), (2, 1e-4)):
        plane = domain.Setup(problem.plane(m), zsetup.method, zsetup.order, zsetup.z_max, zsetup.z_h, zsetup.grid)
        _, A, B, col_scale = plane.matrices(N_Z)
        pairs = eigensolvers.solve_sparse(A, B, 5, near, 1)
        sigma = pairs.values[0]
        assert sigma.imag < -1.5 and np.min(np.abs(values - sigma)) < 1e-6, (m, sigma, values)
        X1 = eigenfunctions.fields_of(plane.problem, pairs.vectors[:, 0], col_scale)
        assert_sidewall_mode(modes[np.argmin(np.abs(values - sigma))], X1, y, m, tol)


def test_kind_follows_the_error_target():
    settings = Settings(sigma_tol=1e-6)
    assert channel.kind(0.1j, 0.99e-7, settings) == "physical"
    assert channel.kind(0.1j, 1.01e-7, settings) == "unresolved"
    assert channel.kind(1e-4, 0.99e-8, settings) == "physical"      # below sigma_floor 0.01: absolute
    assert channel.kind(1e-4, 1.01e-8, settings) == "unresolved"


def test_bad_channels_are_input_errors():
    base = flow(*POINT_B)
    with pytest.raises(InputError, match="width"):
        channel.ChannelProblem(base, 0.0)
    with pytest.raises(InputError, match="sidewalls"):
        channel.ChannelProblem(base, WIDTH, sidewalls="rough")
    problem = channel.ChannelProblem(base, WIDTH)
    with pytest.raises(InputError, match="n_y"):
        channel.matrices(problem, channel.setup(problem, Settings(n=N_Z)), 3, N_Z)


CLI_B = ["channel", "--e", "0.6", "--phi", "0.05", "--h", "12.8", "--nubar", "0.13", "--near", "0.059+0.0717i"]


@pytest.mark.parametrize("args, option", [(["--width", "0.5"], "--width"), (["--width", "5", "--n-y", "4"], "--n-y"),
                                          (["--width", "5", "--sidewalls", "rough"], "--sidewalls")])
def test_cli_bad_input_exits_2_naming_the_option(tmp_path, args, option):
    r = run(CLI_B + args, tmp_path)
    assert r.returncode == 2 and option in r.stderr.splitlines()[-1]


@pytest.mark.slow
def test_cli_channel_json(tmp_path, point_b):
    planes = point_b[2]
    r = run(CLI_B + ["--width", repr(WIDTH), "--nev", "1", "--n-y", "12", "--n", str(N_Z), "--json",
                     "--sigma-tol", "1e-3"], tmp_path)
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    (mode,) = out["eigenvalues"]
    assert abs(complex(mode["re"], mode["im"]) - planes[1]) < 1e-6 and mode["kind"] == "physical"
    assert [s["unknowns"] for s in out["resolutions"]] == [5 * 12 * N_Z, 5 * 8 * 67]


def test_cli_writes_the_modes_and_eigenfunctions(tmp_path):
    """-o: the file reads back with the JSON's eigenvalues, the fields over (mode, y, z) normalised to max
    |velocity| = 1, y across [0, W] and the base flow over z (CF conventions: conftest.assert_conventions)."""
    path = tmp_path / "modes.h5"
    r = run(CLI_B + ["--width", repr(WIDTH), "--nev", "1", "--n-y", "8", "--n", "60", "--json", "-o", str(path)],
            tmp_path)
    assert r.returncode == 0, r.stderr
    (mode,) = json.loads(r.stdout)["eigenvalues"]
    assert_conventions(str(path))
    from granslepc.io import results
    with results.open(str(path)) as ds:
        assert ds.attrs["title"] == "granslepc channel" and ds.attrs["width"] == WIDTH
        assert ds["eigenvalues"].values[0] == complex(mode["re"], mode["im"])
        assert ds["u_hat"].dims == ("mode", "y", "z") and ds["u_hat"].shape == (1, 8, 60)
        velocity = np.array([ds[f"{name}_hat"].values for name in ("u", "v", "w")])
        assert abs(np.abs(velocity).max() - 1) < 1e-12
        assert ds["y"].values[0] == 0 and abs(ds["y"].values[-1] - WIDTH) < 1e-12
        base = flow(*POINT_B).profiles(ds["z"].values)
        assert np.abs(ds["base_nu0"].values - base["nu0"]).max() < 1e-6 * base["nu0"].max()


def test_cli_refuses_a_bad_output_and_too_much_memory_before_solving(tmp_path):
    r = run(CLI_B + ["--width", "5", "-o", str(tmp_path / "missing" / "modes.h5")], tmp_path)
    assert r.returncode == 2 and "--output" in r.stderr.splitlines()[-1]
    r = run(CLI_B + ["--width", "5", "--n-y", "16", "--n", "200", "--max-memory", "0.01"], tmp_path)
    message = r.stderr.splitlines()[-1]
    assert r.returncode == 2 and "n_y 16 x n_z 200" in message and "0.01 GiB" in message, r.stderr
    need = ranges.channel_memory_needed(16, 200) / 2 ** 30     # the real build's form of a complex target
    assert f"about {need:.3g} GiB" in message


def test_solve_refuses_too_much_memory_before_assembling(monkeypatch):
    problem = channel.ChannelProblem(flow(*POINT_B), WIDTH)
    monkeypatch.setattr(channel, "matrices", lambda *args, **kw: pytest.fail("assembled"))
    with pytest.raises(InputError, match=r"n_y 16 x n_z 200 needs about [0-9.]+ GiB for the LU, more than the "
                                         r"limit of 0.01 GiB"):
        channel.solve(problem, 16, 200, B_MODE, max_memory=0.01)


def test_the_memory_limit_holds_this_machine_s_share_of_the_lu():
    """Ranks spread over machines hold their share of the factors: the limit is met by that share (serially 1)."""
    need = 3.0 * 2 ** 30
    with pytest.raises(InputError, match=r"about 3 GiB for the LU, 50% of it on this machine's ranks, more than "
                                         r"the limit of 1 GiB"):
        ranges.channel_memory(16, 200, need, max_memory=1.0, share=0.5)
    ranges.channel_memory(16, 200, need, max_memory=1.0, share=0.25)
    assert parallel.node_share(None) == 1.0


def test_memory_estimate_is_within_a_factor_2_of_mumps(point_b):
    """channel_memory_needed against MUMPS's own numbers at n_y 8, n_z 60 (one rank): its analysis estimate
    INFOG(17) and the memory its factorisation used, INFOG(22)."""
    problem, zsetup, _, _ = point_b
    small = channel.setup(problem, Settings(n=60))
    _, _, info = channel.eigenpairs(problem, small, 8, 60, B_MODE, 1, direct_solver="mumps")
    memory = info["memory"]
    for measured in (memory["mumps_estimate_mib_total"], memory["mumps_factor_mib_total"]):
        assert 0.5 < info["factor_estimate_mib_per_rank"] / measured < 2, (info, measured)
