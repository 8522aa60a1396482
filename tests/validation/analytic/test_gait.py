"""The periodic gait and the gait events (MODEL.md sections 3, 5 and 6 "Gait").

* the apex return map has a fixed point for the paper's walker and it is stable;
* step frequency, step length, speed and stability slope converge as dt halves
  (first order with the paper's discrete control law, fourth with the continuous
  one), and the two laws agree as dt -> 0;
* touch-down and toe-off are located inside the time step, where the event
  conditions hold (not snapped to the grid);
* the time-variant damper makes the leg forces continuous at both events.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.interpolate import CubicHermiteSpline

from hsi_crowd.kernel.engine import EventKind, GaitPhase
from hsi_crowd.model import gait
from hsi_crowd.model.pedestrian import Walker
from hsi_crowd.model.solver import SolverSettings


def _gait_vector(g):
    return np.array([g.step_frequency, g.step_length, g.speed, g.stability_slope])


# ---------------------------------------------------------------------------
# the apex map and its fixed point
# ---------------------------------------------------------------------------
def test_apex_map_has_a_stable_fixed_point_for_the_paper_walker(paper_walker, paper_gait, base_solver):
    z = paper_gait.apex_height
    m = gait.apex_map(paper_walker, z, base_solver)
    assert m["status"] == 0.0
    # the fixed point is refined to |P(z) - z| < 1e-13 m (or a 1e-13 m bracket)
    assert m["apex_height"] == pytest.approx(z, abs=1e-10)
    # P(z) - z changes sign across it (a genuine crossing, not a touching minimum)
    r = [gait.apex_map(paper_walker, z + d, base_solver)["apex_height"] - (z + d) for d in (-2e-3, 2e-3)]
    assert r[0] * r[1] < 0
    # stable: |dP/dz0| < 1 (here ~ -0.96: an oscillating, slowly settling gait)
    assert paper_gait.stable and -1.0 < paper_gait.stability_slope < 0.0
    # a central difference with a 100x larger step agrees with the reported slope to 1e-2
    # (curvature of P over +-1e-4 m)
    h = 1e-4
    slope = (
        gait.apex_map(paper_walker, z + h, base_solver)["apex_height"]
        - gait.apex_map(paper_walker, z - h, base_solver)["apex_height"]
    ) / (2 * h)
    assert slope == pytest.approx(paper_gait.stability_slope, abs=1e-2)
    # a walking gait: apex between the touch-down height and l0, double support exists
    assert paper_walker.leg_length * math.sin(paper_walker.theta0) < z < paper_walker.leg_length
    assert 0 < paper_gait.td_time < paper_gait.to_time < paper_gait.step_time
    assert paper_gait.double_support_time > 0
    # speed and step of normal walking (the paper's Figs. 5-6: about 1.2 m/s)
    assert 1.0 < paper_gait.speed < 1.5 and 1.5 < paper_gait.step_frequency < 2.2


def test_apex_maps_of_many_walkers_are_the_apex_maps_of_each(paper_walker, paper_gait, base_solver):
    """The array call (one kernel call for all rows, as the gait lookup checks its
    interpolated gaits) gives each walker bitwise what a call of its own gives: a row
    that read another row's parameters, or kept state from it, would differ. The rows mix
    angles, stiffnesses and one start without the energy to move (status 20)."""
    from hsi_crowd.kernel import engine

    w = paper_walker
    z = paper_gait.apex_height
    rows = [
        (z, w.mass, w.k_leg, w.leg_length, w.c_leg, w.theta0, w.energy),
        (z + 2e-3, w.mass, 1.05 * w.k_leg, w.leg_length, w.c_leg, w.theta0 + 0.01, w.energy),
        (z, 1.2 * w.mass, w.k_leg, w.leg_length, 0.9 * w.c_leg, w.theta0 - 0.01, 1.2 * w.energy),
        (z, w.mass, w.k_leg, w.leg_length, w.c_leg, w.theta0, 0.5 * w.energy),  # no energy to start
    ]
    many = engine.apex_maps(*np.array(rows).T, base_solver)
    for j, r in enumerate(rows):
        one = engine.apex_map(*r, base_solver)
        assert set(one) == set(many)
        for key, value in one.items():
            np.testing.assert_array_equal(many[key][j], value, err_msg=f"row {j}, {key}")
    assert many["status"].tolist()[:3] == [0.0, 0.0, 0.0] and many["status"][3] == 20.0


def test_step_frequency_at_62_deg_matches_the_bridge(paper_bridge3):
    """The paper: at theta0 = 62 deg (k from eq. 8) the step frequency is 'consistent with'
    f_1 = 1.65 Hz, which is why the responses peak there."""
    s = SolverSettings()
    f = {d: gait.find_gait(Walker.from_degrees(d), s).step_frequency for d in (60, 61, 62, 63, 64)}
    f1 = paper_bridge3.frequencies[0]
    assert f[62] == pytest.approx(f1, rel=0.01)  # within 1 % (1.642 vs 1.652 Hz)
    assert min(f, key=lambda d: abs(f[d] - f1)) == 62
    assert all(f[a] < f[b] for a, b in zip(sorted(f), sorted(f)[1:]))  # steeper legs, faster steps


# ---------------------------------------------------------------------------
# convergence with the time step
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("integrator", ["rk4", "newmark"])
def test_gait_converges_first_order_with_the_paper_law(paper_walker, integrator):
    v = np.array(
        [
            _gait_vector(gait.find_gait(paper_walker, SolverSettings(dt=dt, integrator=integrator)))
            for dt in (4e-3, 2e-3, 1e-3, 5e-4)
        ]
    )
    d = np.abs(np.diff(v, axis=0))
    # step frequency and speed: every halving changes them less, by about half (the
    # discrete law's zero-order hold is first order in dt and dominates both schemes)
    assert np.all(d[1:, [0, 2]] < d[:-1, [0, 2]]), d
    np.testing.assert_allclose(d[:-1, 0] / d[1:, 0], 2.0, rtol=0.25)
    if integrator == "rk4":
        # step length and slope too (with Newmark its own O(dt^2) error of opposite sign
        # makes the small step-length differences non-monotone)
        assert np.all(d[1:, [1, 3]] < d[:-1, [1, 3]]), d
    # from 1 ms to 0.5 ms: step frequency, length, speed change by < 1e-4 relative, the
    # slope by < 5e-5
    assert np.all(d[-1, :3] / np.abs(v[-1, :3]) < 1e-4), d
    assert d[-1, 3] < 5e-5


def test_gait_converges_fourth_order_with_the_continuous_law(paper_walker):
    v = np.array(
        [
            _gait_vector(gait.find_gait(paper_walker, SolverSettings(dt=dt, control="continuous")))
            for dt in (4e-3, 2e-3, 1e-3)
        ]
    )
    d = np.abs(np.diff(v, axis=0))
    # RK4 with events located inside the step: ~14x per halving (>= 8 asked), and at
    # 1 ms the step frequency / length / speed are settled to 1e-8 relative
    assert np.all(d[0, :3] / d[1, :3] > 8.0), d
    assert np.all(d[1, :3] / np.abs(v[-1, :3]) < 1e-8), d
    # the slope is a central difference of the map (step 1e-6 m): noise ~1e-9, bound 1e-6
    assert d[1, 3] < 1e-6


def test_paper_and_continuous_laws_agree_as_dt_vanishes(paper_walker):
    """MODEL.md 4: the discrete law and its continuous limit must agree as dt -> 0."""
    cont = _gait_vector(gait.find_gait(paper_walker, SolverSettings(dt=1e-3, control="continuous")))
    p1 = _gait_vector(gait.find_gait(paper_walker, SolverSettings(dt=5e-4)))
    p2 = _gait_vector(gait.find_gait(paper_walker, SolverSettings(dt=2.5e-4)))
    # the paper law's own gait is O(dt) away: 2.6e-5 relative at 0.25 ms ...
    assert np.all(np.abs(p2[:3] - cont[:3]) / cont[:3] < 1e-4)
    # ... and its Richardson extrapolation 2 p(dt/2) - p(dt) removes that first-order
    # term: what is left (second order, ~5e-9) must be below 1e-6 relative
    rich = 2 * p2 - p1
    np.testing.assert_allclose(rich[:3], cont[:3], rtol=1e-6)
    assert rich[3] == pytest.approx(cont[3], abs=1e-5)


# ---------------------------------------------------------------------------
# events inside the step
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("which", ["rigid", "bridge"])
def test_events_are_located_inside_the_step(which, base_walk, rigid_walk, paper_walker, paper_bridge3):
    ds = (rigid_walk if which == "rigid" else base_walk).dataset
    dt = ds.attrs["solver_dt_s"]
    t = ds.time.values
    kind = ds.event_kind.values
    et, ex = ds.event_time.values, ds.event_x.values
    tdto = (kind == EventKind.TOUCH_DOWN) | (kind == EventKind.TOE_OFF)
    assert tdto.sum() > 100
    # not on the grid: snapping would put every event exactly on a multiple of dt
    frac = et[tdto] / dt
    assert np.min(np.abs(frac - np.round(frac))) > 1e-6
    # the grid point before an event still has the old phase, the one after the new one
    ph = ds.gait_phase.values
    lo = np.floor(et[tdto] / dt + 1e-9).astype(int)
    before = np.where(kind[tdto] == EventKind.TOUCH_DOWN, GaitPhase.SINGLE_SUPPORT, GaitPhase.DOUBLE_SUPPORT)
    after = np.where(kind[tdto] == EventKind.TOUCH_DOWN, GaitPhase.DOUBLE_SUPPORT, GaitPhase.SINGLE_SUPPORT)
    inside = lo + 1 < t.size
    np.testing.assert_array_equal(ph[lo[inside]], before[inside])
    np.testing.assert_array_equal(ph[lo[inside] + 1], after[inside])
    # The event conditions hold at the located instants. State between grid points by
    # cubic Hermite interpolation (positions and velocities; error ~1e-9 m here); the
    # conditions are met to 1e-6 m, whereas an event snapped to the grid misses by up to
    # u' dt ~ 1e-3 m.
    ok = np.isfinite(ds.com_x.values)
    u = CubicHermiteSpline(t[ok], ds.com_x.values[ok], ds.com_vx.values[ok])
    z = CubicHermiteSpline(t[ok], ds.com_z.values[ok], ds.com_vz.values[ok])
    if which == "bridge":
        Y = ds.modal_displacement.values
        V = ds.modal_velocity.values
        Ys = [CubicHermiteSpline(t, Y[:, i], V[:, i]) for i in range(Y.shape[1])]

        def w(tt, xx):
            ph_ = paper_bridge3.mode_shapes(xx)
            return sum(ph_[i] * Ys[i](tt) for i in range(len(Ys)))
    else:

        def w(tt, xx):
            return np.zeros(np.size(tt))

    l0, th = paper_walker.leg_length, paper_walker.theta0
    td = (kind == EventKind.TOUCH_DOWN) & (et < t[ok][-1])
    ttd = et[td]
    # touch-down: foot at u + l0 cos(theta0), swing tip on the (moving) deck
    np.testing.assert_allclose(ex[td], u(ttd) + l0 * math.cos(th), atol=1e-6)
    np.testing.assert_allclose(z(ttd) - l0 * math.sin(th), w(ttd, ex[td]), atol=1e-6)
    # toe-off: the trailing leg is back at rest length
    to = (kind == EventKind.TOE_OFF) & (et < t[ok][-1])
    tto = et[to]
    L = np.hypot(u(tto) - ex[to], z(tto) - w(tto, ex[to]))
    np.testing.assert_allclose(L, l0, atol=1e-6)


def test_leg_forces_are_continuous_at_touch_down_and_toe_off(base_walk):
    """Time-variant damper (paper eqs. 2-4): the leading leg lands with no damping and
    the trailing leg leaves with none, so each leg's force is zero at its own event.

    Extrapolating the leg's force linearly from the two grid points on its contact side
    to the event instant gives ~0.01 N; a constant damper would jump by c |L'| ~ 80 N.
    """
    ds = base_walk.dataset
    dt = ds.attrs["solver_dt_s"]
    g = ds.grf.values
    kind, et, el = ds.event_kind.values, ds.event_time.values, ds.event_leg.values
    n = ds.time.size
    worst = {EventKind.TOUCH_DOWN: 0.0, EventKind.TOE_OFF: 0.0}
    first = {EventKind.TOUCH_DOWN: 0.0, EventKind.TOE_OFF: 0.0}
    for e in np.nonzero((kind == EventKind.TOUCH_DOWN) | (kind == EventKind.TOE_OFF))[0]:
        s, te, ke = el[e], et[e], EventKind(int(kind[e]))
        if ke == EventKind.TOUCH_DOWN:
            a = int(np.ceil(te / dt))
            b = a + 1
        else:
            a = int(np.floor(te / dt))
            b = a - 1
        if max(a, b) >= n:
            continue
        f0 = g[a, s] + (g[b, s] - g[a, s]) * (te - a * dt) / ((b - a) * dt)
        worst[ke] = max(worst[ke], abs(f0))
        first[ke] = max(first[ke], abs(g[a, s]))
    assert worst[EventKind.TOUCH_DOWN] < 0.1 and worst[EventKind.TOE_OFF] < 0.1, worst
    # the samples next to the events are not trivially zero (the force does rise)
    assert first[EventKind.TOUCH_DOWN] > 1.0 and first[EventKind.TOE_OFF] > 1.0, first
