"""The event search on a step's interpolant (hsi_crowd.kernel._kernel, _g_interp and _locate).

The kernel finds a gait event (touch-down, toe-off, mid-stance) inside a step on the
quintic Hermite interpolant of the walker's and the deck's states at the step's ends, by
Newton's method on the interpolant's exact slope dg/dtheta, which it also hands to the
substep's Newton polish. Checked here against an independent construction: the quintic
written as the polynomial through the six end conditions (a linear solve, not the Hermite
basis the kernel spells out), the deck's deflection from the bridge's own
``mode_shapes``, the root by scipy's Brent method, and the slope by central differences.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from hsi_crowd.kernel import engine
from hsi_crowd.model.bridge import TabulatedModes, paper_bridge

H = 1e-3  # [s] the step
L0 = 1.0  # [m] leg length
THETA0 = 1.2  # [rad] angle of attack
TD, TO, VLO = engine.EventKind.TOUCH_DOWN, engine.EventKind.TOE_OFF, engine.EventKind.MID_STANCE


def _ends(p0, v0, a0, j):
    """(value, rate, acceleration) at a step's start and end for a motion of constant jerk j."""
    p1 = p0 + v0 * H + 0.5 * a0 * H**2 + j * H**3 / 6.0
    return np.array([[p0, v0, a0], [p1, v0 + a0 * H + 0.5 * j * H**2, a0 + j * H]])


def _quintic(e):
    """The polynomial (in theta) with value, d/dtheta = h d/dt and d2/dtheta2 = h^2 d2/dt2
    of the ends e: the independent twin of the kernel's Hermite basis."""
    A = np.array(
        [
            [1, 0, 0, 0, 0, 0],
            [0, 1, 0, 0, 0, 0],
            [0, 0, 2, 0, 0, 0],
            [1, 1, 1, 1, 1, 1],
            [0, 1, 2, 3, 4, 5],
            [0, 0, 2, 6, 12, 20],
        ],
        float,
    )
    b = np.array([e[0, 0], H * e[0, 1], H * H * e[0, 2], e[1, 0], H * e[1, 1], H * H * e[1, 2]])
    return np.polynomial.Polynomial(np.linalg.solve(A, b))


def _deck_ends(nm):
    """A deck in motion: the modes' (Y, V, A) at the start and end of the step."""
    Y0 = np.array([-2.1e-3, 3.0e-4, -1.2e-4])[:nm]
    V0 = np.array([1.9e-2, -1.1e-2, 6.0e-3])[:nm]
    A0 = np.array([0.45, -0.32, 0.21])[:nm]
    J = np.array([-30.0, 55.0, -80.0])[:nm]
    e = [_ends(Y0[i], V0[i], A0[i], J[i]) for i in range(nm)]
    return np.array([[e[i][k // 3, k % 3] for i in range(nm)] for k in range(6)]), e


def _tabulated():
    """The paper's bridge in 3 modes as sampled shapes (the kernel's table path)."""
    return TabulatedModes.from_beam(paper_bridge(3), n_stations=201, n_grid=4001)


def _touch_down(bridge, x_tip, gap, tip_speed):
    """A swing tip at x_tip [m] above the deck by ``gap`` [m] at the step's start,
    descending at ``tip_speed`` [m/s]: the walker's ends and the independent g(theta)."""
    nm = bridge.n_modes
    ends, e = _deck_ends(nm)
    x0 = x_tip - L0 * math.cos(THETA0)
    u = _ends(x0, 1.3, 0.4, 2.0)
    w0 = float(bridge.mode_shapes(x_tip)[:, 0] @ ends[0])
    z = _ends(L0 * math.sin(THETA0) + w0 + gap, -tip_speed, 2.5, -40.0)
    pu, pz, py = _quintic(u), _quintic(z), [_quintic(ei) for ei in e]

    def g(th):
        x = pu(th) + L0 * math.cos(THETA0)
        phi = bridge.mode_shapes(x)[:, 0]
        return pz(th) - L0 * math.sin(THETA0) - sum(phi[i] * py[i](th) for i in range(nm))

    return u, z, ends, g


@pytest.mark.parametrize("deck", ["sine", "table"])
def test_touch_down_function_and_slope_on_the_interpolant(deck):
    bridge = paper_bridge(3) if deck == "sine" else _tabulated()
    # x_tip mid-cell of the table (nodes every 10.5 mm): no node within the step's 1.3 mm
    u, z, ends, g = _touch_down(bridge, 13.1232, 1.4e-4, 0.3)
    for th in (0.0, 0.137, 0.5, 0.862, 1.0):
        gk, sk = engine.event_on_step(th, TD, H, u, z, L0, THETA0, deck_ends=ends, bridge=bridge)
        # the same quintic by another construction: rounding of metre-sized terms (1e-16 m)
        # amplified by the linear solve's condition (~1e3)
        assert gk == pytest.approx(g(th), abs=1e-13)
        d = 1e-5
        lo, hi = max(th - d, 0.0), min(th + d, 1.0)
        fd = (g(hi) - g(lo)) / (hi - lo)
        # central difference of a function with |g'''| ~ 1e-7 m: error below 1e-17 m;
        # rounding 1e-13 m / 1e-5 = 1e-8 m of a slope of 3e-4 m; one-sided at the ends
        # adds |g''| d / 2 ~ 5e-11 m
        assert sk == pytest.approx(fd, abs=2e-8), (th, sk, fd)


@pytest.mark.parametrize("deck", ["sine", "table"])
def test_the_decks_own_motion_in_the_slope(deck):
    """A walker standing still over a moving deck: the slope is the deck's alone,
    -sum phi_i(x) dY_i/dtheta (the shapes' x-derivative term needs a moving tip)."""
    bridge = paper_bridge(3) if deck == "sine" else _tabulated()
    ends, e = _deck_ends(3)
    x_tip = 9.87
    u = np.array([[x_tip - L0 * math.cos(THETA0), 0.0, 0.0]] * 2)
    z = np.array([[L0 * math.sin(THETA0), 0.0, 0.0]] * 2)
    phi = bridge.mode_shapes(x_tip)[:, 0]
    for th in (0.0, 0.4, 1.0):
        _, sk = engine.event_on_step(th, TD, H, u, z, L0, THETA0, deck_ends=ends, bridge=bridge)
        dy = [_quintic(ei).deriv()(th) for ei in e]
        want = -sum(phi[i] * dy[i] for i in range(3))
        # exact arithmetic of the same sum up to rounding (a few 1e-16 of 2e-5 m)
        assert sk == pytest.approx(want, rel=1e-11, abs=1e-19)


def test_toe_off_and_mid_stance_slopes():
    bridge = paper_bridge(3)
    ends, e = _deck_ends(3)
    xf = 12.0  # [m] the trailing foot
    shapes = bridge.mode_shapes(xf)[:, 0]
    u = _ends(xf + 0.5, 1.2, 0.3, 1.0)
    z = _ends(0.8661 + 1e-3, 0.25, -3.0, 10.0)
    pu, pz, py = _quintic(u), _quintic(z), [_quintic(ei) for ei in e]

    def g_to(th):
        wf = sum(shapes[i] * py[i](th) for i in range(3))
        return L0 - math.hypot(pu(th) - xf, pz(th) - wf)

    for th in (0.0, 0.31, 0.77, 1.0):
        gk, sk = engine.event_on_step(th, TO, H, u, z, L0, THETA0, xf, ends, bridge, foot_shapes=shapes)
        assert gk == pytest.approx(g_to(th), abs=1e-13)  # as for the touch-down
        d = 1e-5
        lo, hi = max(th - d, 0.0), min(th + d, 1.0)
        assert sk == pytest.approx((g_to(hi) - g_to(lo)) / (hi - lo), abs=2e-8)
        gm, sm = engine.event_on_step(th, VLO, H, u, z, L0, THETA0, xf + 0.5012)
        assert gm == pytest.approx(xf + 0.5012 - pu(th), abs=1e-14)
        assert sm == pytest.approx(-pu.deriv()(th), rel=1e-12)  # -du/dtheta, exactly the same polynomial


@pytest.mark.parametrize("deck", ["sine", "table"])
@pytest.mark.parametrize("gap", [1e-7, 4.0e-5, 1.5e-4, 2.9e-4])
def test_the_located_touch_down_is_the_interpolants_root(deck, gap):
    """The root to |g| < 1e-13 m (the kernel's bar), where Brent's method on the
    independent quintic puts it; the slope returned is the one there."""
    bridge = paper_bridge(3) if deck == "sine" else _tabulated()
    u, z, ends, g = _touch_down(bridge, 20.3172, gap, 0.3)
    th, slope = engine.locate_event_on_step(TD, H, u, z, L0, THETA0, deck_ends=ends, bridge=bridge)
    want = brentq(g, 0.0, 1.0, xtol=1e-15, rtol=1e-15)
    # |g| < 1e-13 m over a slope of about 3e-4 m per step: within 4e-10 of a step
    assert 0.0 < th <= 1.0
    assert th == pytest.approx(want, abs=1e-9)
    gk, sk = engine.event_on_step(th, TD, H, u, z, L0, THETA0, deck_ends=ends, bridge=bridge)
    assert abs(gk) < 1e-13
    assert slope == sk


def test_no_crossing_over_the_step():
    bridge = paper_bridge(3)
    u, z, ends, g = _touch_down(bridge, 20.3172, 1e-3, 0.3)  # 1 mm above, 0.3 mm of descent
    assert g(1.0) > 0.0
    th, _ = engine.locate_event_on_step(TD, H, u, z, L0, THETA0, deck_ends=ends, bridge=bridge)
    assert th == -1.0


def test_rigid_ground_toe_off_is_located():
    """On rigid ground (no modes) a toe-off: the trailing leg reaches l0 in the step."""
    xf = 3.0
    u = _ends(xf + 0.5, 1.2, 0.3, 1.0)
    z0 = math.sqrt(L0**2 - 0.5**2) - 6.0e-4  # leg 0.3 mm short of l0, lengthening at ~1.2 mm/ms
    z = _ends(z0, 0.2, -2.0, 0.0)
    pu, pz = _quintic(u), _quintic(z)

    def g(th):
        return L0 - math.hypot(pu(th) - xf, pz(th))

    th, slope = engine.locate_event_on_step(TO, H, u, z, L0, THETA0, xf, span=40.0)
    assert th == pytest.approx(brentq(g, 0.0, 1.0, xtol=1e-15, rtol=1e-15), abs=1e-9)
    d = 1e-5
    assert slope == pytest.approx((g(th + d) - g(th - d)) / (2 * d), abs=2e-8)
