import math

import numpy as np
import pytest

from conftest import POINT_B, flow
from granslepc.flows import baseflow, inverse
from granslepc.physics import model
from granslepc.physics.model import Material


def test_profile_satisfies_odes_and_far_field_condition():
    b = flow(*POINT_B)
    z = np.linspace(0, 3 * b.h, 400)
    p = b.profiles(z)
    # the dense-output profile obeys the ODEs: compare a centred difference of nu0 with the exact derivative
    h = 1e-4
    dnu_fd = (b.state(z[1:] + h)[0] - b.state(z[1:] - h)[0]) / (2 * h)
    np.testing.assert_allclose(dnu_fd, p["dnu0"][1:], rtol=1e-5, atol=1e-9)
    # heat flux f3 T^1/2 T' vanishes far from the plane (eq 3.6)
    f3 = model.constitutive(b.material, p["nu0"])["f3"][0]
    flux = f3 * np.sqrt(p["T0"]) * p["dT0"]
    assert abs(flux[-1]) < 1e-8 * abs(flux[0])
    # wall conditions (3.8): stress f2 T^1/2 u0' = phi f6 T^1/2 u0
    f = model.constitutive(b.material, np.array(b.nu_wall))
    assert math.isclose(f["f2"][0] * p["du0"][0], b.material.phi * f["f6"][0] * b.u_slip, rel_tol=1e-10)


def test_h_and_nubar_definitions():
    b = flow(*POINT_B)
    assert math.isclose(b.state([b.h])[0][0], 0.01 * b.nu_max, rel_tol=1e-8)
    z = np.linspace(0, b.h, 20001)
    assert math.isclose(np.trapz(b.state(z)[0], z) / b.h, b.nubar, rel_tol=1e-6)
    assert b.inverted and b.z_nu_max > 0
    assert b.thickness() == (b.h, b.nubar)
    for level in (0.001, 0.1):   # other definitions of the thickness (run/paper/eigenfunction_cases.py)
        h, nubar = b.thickness(level)
        assert math.isclose(b.state([h])[0][0], level * b.nu_max, rel_tol=1e-8) and (h > b.h) == (level < 0.01)
        z = np.linspace(0, h, 20001)
        assert math.isclose(np.trapz(b.state(z)[0], z) / h, nubar, rel_tol=1e-6)
    with pytest.raises(ValueError, match="level"):
        b.thickness(1.0)


@pytest.mark.slow
@pytest.mark.parametrize("h, nubar, guess", [(12.8, 0.13, (21.2, 0.06)), (10.0, 0.13, (20.5, 0.1)),
                                              (8.0, 0.23, (20.5, 0.1))])
def test_inverse_map_round_trip(h, nubar, guess):
    b = inverse.solve(Material(), h, nubar, tol=1e-9, guess=guess)
    assert abs(b.h - h) <= 1e-9 * h and abs(b.nubar - nubar) <= 1e-9 * nubar
    again = baseflow.solve(Material(), b.theta_deg, b.nu_wall)
    assert math.isclose(again.h, h, rel_tol=1e-8) and math.isclose(again.nubar, nubar, rel_tol=1e-8)


@pytest.mark.slow
def test_a_neighbours_slip_velocity_does_not_hide_the_flow():
    """phi 0.35, 28 deg: the flow at nu0(0) = 0.59 has u_s = 0.1007; its neighbour at 0.5425 has 0.2708. Above
    the root the shots reach packing, so a scan started from the neighbour's u_s runs away from the root; the
    solver must still find the same flow as a scan from the bottom (the decaying solution: residual ~ 0)."""
    material = Material(e=0.6, phi=0.35)
    neighbour = baseflow.solve(material, 28.0, 0.5425, rtol=1e-8)
    fresh = baseflow.solve(material, 28.0, 0.59, rtol=1e-8)
    guessed = baseflow.solve(material, 28.0, 0.59, u_guess=neighbour.u_slip, rtol=1e-8)
    assert neighbour.u_slip > 2 * fresh.u_slip
    assert guessed.u_slip == pytest.approx(fresh.u_slip, rel=1e-7) and guessed.h == pytest.approx(fresh.h, rel=1e-7)
    far = fresh.profiles(np.array([fresh.z_cut]))
    assert abs(far["dT0"][0]) < 1e-5 * far["T0"][0]


@pytest.mark.parametrize("theta, nu_wall, why", [(12.0, 0.3, "heat to infinity|thinner than a grain"),
                                                 (16.0, 0.2, "thinner than a grain"),
                                                 (22.5, 0.3, "collapses|nu_m")])
def test_no_steady_flow_is_reported_with_reason(theta, nu_wall, why):
    with pytest.raises(baseflow.NoSteadyFlow, match=why):
        baseflow.solve(Material(), theta, nu_wall)


@pytest.mark.parametrize("theta, nu_wall, name", [(0.0, 0.1, "theta"), (95.0, 0.1, "theta"), (20.0, 0.6, "nu_wall"),
                                                  (20.0, -0.1, "nu_wall")])
def test_bad_controls(theta, nu_wall, name):
    with pytest.raises(ValueError, match=name):
        baseflow.solve(Material(), theta, nu_wall)


def test_inverse_from_a_guess_without_flow_is_reported():
    """(h 3, nubar 0.02) has a steady flow (theta about 18 degrees), but not from a guess above the range."""
    with pytest.raises(baseflow.NoSteadyFlow, match="initial guess theta = 30"):
        inverse.solve(Material(), 3.0, 0.02, guess=(30.0, 0.3))


def test_compiled_shots_agree_with_dense_shots():
    """The root finder's shots (compiled DOP853, the event step redone by solve_ivp) and the dense shots
    (solve_ivp throughout) give the same kind, and T0'/T0 and the cut to the integration error, on both sides
    of point B's slip velocity and where T0 collapses."""
    material = Material(e=0.6, phi=0.05)
    theta, nu_wall = math.radians(21.270943298), 0.06148000876
    for u in (1.0, 24.0, 24.41, 24.43):
        fast = baseflow._shoot(material, theta, nu_wall, u)
        dense = baseflow._shoot(material, theta, nu_wall, u, dense=True)
        assert fast.kind == dense.kind, u
        if math.isfinite(dense.residual):
            assert fast.residual == pytest.approx(dense.residual, rel=1e-5), u
            assert fast.z_cut == pytest.approx(dense.z_cut, rel=1e-5), u
        else:
            assert fast.residual == -math.inf, u


def test_a_shot_whose_event_step_degenerates_is_classified():
    """Met by the critical search at h 21 (a Newton trial far from the flow): the step that reaches packing
    degenerates, which broke the dense interpolant of the redone step; the shot is classified instead."""
    shot = baseflow._shoot(Material(e=0.6, phi=0.05), 0.3883357585687383, 0.40231257422790256, 0.4096, rtol=1e-6)
    assert shot.kind == "under" and shot.residual == -math.inf   # T0 collapses in that step
