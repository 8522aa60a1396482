"""Paired force models (hsi_crowd.simulate.paired; the deck-alone loads of hsi_crowd.kernel.engine):
the compiled moving loads against independent constructions, the walkers' force harmonics, the heavy-deck limit, and
the separation of the paired draws from the HSI ones."""

import math

import numpy as np
import pytest
from numba import njit

from hsi_crowd.crowd.arrivals import ExplicitArrivals, PoissonArrivals
from hsi_crowd.crowd.population import LITERATURE_POPULATION, PAPER_PEDESTRIAN_POPULATION
from hsi_crowd.crowd.spec import CrowdSpec
from hsi_crowd.crowd.walkers import Walkers
from hsi_crowd.kernel import engine
from hsi_crowd.model.bridge import SimplySupportedBeam, TabulatedModes, paper_bridge
from hsi_crowd.model.pedestrian import PAPER_WALKER
from hsi_crowd.model.solver import SolverSettings
from hsi_crowd.simulate.crowd import crowd_footfalls, draw_crowd, simulate_crowd, simulate_crowd_statistics
from hsi_crowd.simulate.moving_force import HarmonicLoad, harmonic_load_from_walk, harmonic_moving_load, modal_response
from hsi_crowd.simulate.paired import (
    NO_PAIRED_MODELS,
    PairedModels,
    footfalls_exact,
    harmonic_amplitudes,
    paired_seed,
    paired_statistics,
)
from hsi_crowd.simulate.walk import simulate_walk

SOLVER = SolverSettings()
DT = SOLVER.dt


@pytest.fixture(scope="module")
def paper_gait():
    from hsi_crowd.model.gait import find_gait

    return find_gait(PAPER_WALKER, SOLVER)


@pytest.fixture(scope="module")
def paper_footfall(paper_gait):
    w = PAPER_WALKER
    a = lambda v: np.array([float(v)])  # noqa: E731
    return footfalls_exact(
        Walkers(
            mass=a(w.mass),
            k_leg=a(w.k_leg),
            leg_length=a(w.leg_length),
            damping_ratio=a(w.leg_damping_ratio),
            theta0=a(w.theta0),
            energy=a(w.energy),
            apex_height=a(paper_gait.apex_height),
            step_time=a(paper_gait.step_time),
        ),
        SOLVER,
    )


def _one_walker(gait, arrival=0.7):
    w = PAPER_WALKER
    a = lambda v: np.array([float(v)])  # noqa: E731
    return Walkers(
        mass=a(w.mass),
        k_leg=a(w.k_leg),
        leg_length=a(w.leg_length),
        damping_ratio=a(w.leg_damping_ratio),
        theta0=a(w.theta0),
        energy=a(w.energy),
        arrival=a(arrival),
        x0=a(-SOLVER.approach_steps * gait.step_length),
        apex_height=a(gait.apex_height),
        apex_speed=a(gait.apex_speed),
    )


def _stats_of(bridge, t, q, stations):
    """Station statistics from numpy's exact modal integration (independent of the kernel);
    q is (n_time, n_modes)."""
    Y, V, A = modal_response(bridge, t, q)
    phi = bridge.mode_shapes(np.asarray(stations))
    w, a = Y @ phi, A @ phi
    return {
        "peak_acceleration": np.abs(a).max(axis=0),
        "peak_displacement": np.abs(w).max(axis=0),
        "rms_acceleration": np.sqrt((a**2).mean(axis=0)),
        "rms_displacement": np.sqrt((w**2).mean(axis=0)),
        "_a": a,
    }


# ------------------------------------------------------------------ the walker's force
def test_footfall_harmonics_match_a_fit_over_sixty_steps(paper_footfall):
    """The DLFs from one (mean) footfall against a Fourier fit of the total force over the
    60 steps of a 42 m rigid-ground walk (hsi_crowd.simulate.moving_force.harmonic_load_from_walk,
    an independent route). The walk still carries its start transient (a slowly decaying
    left-right alternation of ~0.6 % in DLF1), which the fit averages: 1e-3 relative."""
    walk = simulate_walk(PAPER_WALKER, bridge=None, solver=SOLVER, rigid_span=42.0)
    fit = harmonic_load_from_walk(walk.dataset)
    ff = paper_footfall
    assert ff.valid.all()
    for h in range(3):
        assert ff.dlf[0, h + 1] == pytest.approx(fit.alphas[h], rel=1e-3)
        # phases: the fit's refer to t = 0, the footfall's to its touch-down at t_td:
        # sin(h w (t - t_td) - phi) = sin(h w t - (phi + h w t_td))
        shift = 2 * np.pi * (h + 1) * ff.t_td[0] / ff.step_time[0]
        d = (fit.phases[h] - (ff.phase[0, h] + shift)) % (2 * np.pi)
        assert min(d, 2 * np.pi - d) < 0.02, h
    assert 1.0 / ff.step_time[0] == pytest.approx(fit.step_frequency, rel=1e-4)
    # the mean force carries the weight (impulse balance over a period of the gait)
    assert ff.dlf[0, 0] == pytest.approx(1.0, abs=2e-4)


def test_footfall_starts_and_ends_at_zero_and_its_impulse_is_the_step_weight(paper_footfall):
    ff = paper_footfall
    F = ff.force[0]
    assert F[0] == 0.0  # the leading leg lands at rest length with no damping
    n_c = int(ff.contact_time[0] / DT)
    assert np.all(F[n_c + 1 :] == 0.0) and F[n_c - 1] > 0.0
    assert abs(F[n_c]) < 0.02 * F.max()  # the trailing leg leaves at rest length with no damping
    # a periodic gait puts one footfall per step: its impulse is the weight times the step time
    impulse = np.trapezoid(F, dx=DT)
    assert impulse == pytest.approx(PAPER_WALKER.mass * engine.G * ff.step_time[0], rel=1e-3)


def test_dlf_in_walk_json(paper_footfall):
    s = simulate_walk(PAPER_WALKER, bridge=paper_bridge(3), solver=SOLVER).summary
    assert s["dlf1"] == pytest.approx(paper_footfall.dlf[0, 1], rel=1e-12)
    assert 0.4 < s["dlf1"] < 0.7  # the spring-mass walker pushes harder than measured people


def test_footfall_table_interpolates_the_exact_footfalls():
    """The family table (cubic in theta0 between 0.5 deg nodes) against exact footfalls of
    a drawn crowd: the table only saves time, so it must be close. Bands: DLF1 1e-3
    relative, step time 1e-4 relative, touch-down time 1e-5 s, profile 1 % of the weight."""
    d = draw_crowd(
        CrowdSpec(LITERATURE_POPULATION, PoissonArrivals.from_density(0.5, 2.0, 1.3), 20.0), solver=SOLVER, seed=4
    )
    a = d.accepted
    ft = crowd_footfalls(d, LITERATURE_POPULATION, SOLVER)
    fe = footfalls_exact(d.accepted_walkers(), SOLVER)
    ok = fe.valid
    assert ok.sum() >= 10 and np.array_equal(ft.valid, ok)
    np.testing.assert_allclose(ft.dlf[ok, 1], fe.dlf[ok, 1], rtol=1e-3)
    np.testing.assert_allclose(ft.step_time[ok], fe.step_time[ok], rtol=1e-4)
    np.testing.assert_allclose(ft.t_td[ok], fe.t_td[ok], atol=1e-5)
    n = min(ft.force.shape[1], fe.force.shape[1])
    err = np.abs(ft.force[ok, :n] - fe.force[ok, :n]).max(axis=1) / (d.mass[a][ok] * engine.G)
    assert err.max() < 0.01


# ------------------------------------------------------------------ the compiled loads
def test_harmonic_loads_match_numpy_moving_harmonic_load():
    """One walker's harmonic load from the compiled kernel against hsi_crowd.simulate.moving_force's
    HarmonicLoad over the same grid and numpy's modal recurrence: the same force, so the
    same response to 1e-9 of its peak (the kernel's sines come from rotation tables)."""
    b = paper_bridge(3)
    W, f, v, psi, x0, t0 = 785.0, 1.83, 1.21, 0.7, -2.0, 0.9
    alphas, phases = harmonic_amplitudes("setra", f)
    T_on, T_off = t0 - x0 / v, t0 + (b.span - x0) / v
    ns = int(T_off / DT) + 400
    _, _, _, kind, tab, _ = b.kernel_arrays()  # analytic sines
    q = np.zeros((3, ns))
    engine.harmonic_modal_loads(
        q,
        DT,
        weight=[W],
        frequency=[f],
        phase=[psi],
        t0=[t0],
        t_on=[T_on],
        t_off=[T_off],
        x0=[x0],
        speed=[v],
        alphas=alphas,
        phases=phases,
        deck=(kind, tab),
        span=b.span,
    )
    t = np.arange(ns) * DT
    # the same load: theta = 2 pi f (t - t0) + psi, so sin(h theta - phi_h) = sin(2 pi h f t - phi_h')
    ph = [(h + 1) * (2 * np.pi * f * t0 - psi) + phases[h] for h in range(3)]
    load = HarmonicLoad(W, f, v, tuple(alphas[0]), tuple(ph), x0=x0 - v * t0, source="test")
    ref = harmonic_moving_load(load, b, t)
    x = load.position(t)
    inside = (x >= 0) & (x <= b.span) & (t >= np.ceil(T_on / DT) * DT - 1e-12)
    q_ref = np.where(inside, load.force(t), 0.0)[:, None] * b.mode_shapes(np.clip(x, 0, b.span)).T
    np.testing.assert_allclose(q.T, q_ref, rtol=0, atol=1e-9 * np.abs(q_ref).max())
    Y, _, A = modal_response(b, t, q.T)
    assert np.abs(A - ref["modal_acceleration"].values).max() < 1e-6 * np.abs(A).max() + 1e-12


def test_harmonic_loads_on_tabulated_sine_modes_match_the_analytic_shapes():
    """Tabulated shapes (4001 stations of the same sines) through the table path: the loads
    agree with the analytic-sine path to the table's interpolation error (~1e-6 relative)."""
    b = paper_bridge(2)
    x = np.linspace(0.0, b.span, 4001)
    tb = TabulatedModes(
        b.span,
        tuple(b.frequencies),
        tuple(b.modal_masses),
        tuple(b.damping_ratios),
        tuple(x),
        tuple(map(tuple, b.mode_shapes(x))),
        width=2.0,
    )
    load = dict(
        weight=[700.0],
        frequency=[1.9],
        phase=[0.2],
        t0=[0.0],
        t_on=[2.0],
        t_off=[2.0 + b.span / 1.3],
        x0=[-2.6],
        speed=[1.3],
    )
    al, ph = harmonic_amplitudes("setra", 1.9)
    ns = int(load["t_off"][0] / DT) + 10
    qs, qt = np.zeros((2, ns)), np.zeros((2, ns))
    engine.harmonic_modal_loads(qs, DT, **load, alphas=al, phases=ph, deck=b.kernel_arrays()[3:5], span=b.span)
    engine.harmonic_modal_loads(qt, DT, **load, alphas=al, phases=ph, deck=tb.kernel_arrays()[3:5], span=b.span)
    assert np.abs(qs - qt).max() < 1e-5 * np.abs(qs).max()


def test_footfall_loads_match_a_direct_construction(paper_gait, paper_footfall):
    """One walker's footfalls on the deck: the compiled assembly against a numpy
    construction of every foot's force at its own position (np.interp of the footfall at
    the grid's times after each touch-down): the same modal loads to 1e-9."""
    b = paper_bridge(3)
    wa = _one_walker(paper_gait)
    ff = paper_footfall
    out = paired_statistics(b, wa, ff, PairedModels(("moving_force",)), SOLVER, (21.0, 10.5), seed=1, time_series=True)
    ns = out["_n_samples"]
    t = np.arange(ns) * DT
    t0 = math.ceil(wa.arrival[0] / DT - 1e-12) * DT
    xa = wa.x0[0] + ff.x_td[0]
    tau = np.arange(ff.force.shape[1]) * DT
    q = np.zeros((ns, 3))
    m = np.arange(-10, 200)
    for k in m:
        x = xa + k * ff.step_length[0]
        if not 0.0 <= x <= b.span:
            continue
        td = t0 + ff.t_td[0] + k * ff.step_time[0]
        F = np.interp(t - td, tau, ff.force[0], left=0.0, right=0.0)
        q -= F[:, None] * b.mode_shapes(np.array([x]))[:, 0][None, :]
    ref = _stats_of(b, t, q, (21.0, 10.5))
    for k in ("peak_acceleration", "peak_displacement", "rms_acceleration", "rms_displacement"):
        np.testing.assert_allclose(out["moving_force"][k], ref[k], rtol=1e-9)
    np.testing.assert_allclose(
        out["_series"]["moving_force"][:, 1], ref["_a"][:, 0], rtol=0, atol=1e-9 * np.abs(ref["_a"]).max()
    )


def test_modal_statistics_running_rms_and_short_runs():
    """The 1 s running RMS of the compiled statistics against numpy over a random load;
    a run shorter than the window takes the RMS of what there is."""
    b = paper_bridge(2)
    rng = np.random.default_rng(0)
    for ns in (5000, 600):
        q = rng.normal(size=(2, ns)) * 100.0
        phi = np.ascontiguousarray(b.mode_shapes(np.array([10.0])).T)
        st, rec = engine.deck_response(
            q, DT, b.angular_frequencies, b.damping_ratios, b.modal_masses, phi, 1000, time_series=True
        )
        assert rec.shape == (ns, 2)
        a = rec[:, 1]
        if ns >= 1000:
            run = np.sqrt(np.convolve(a**2, np.ones(1000), "valid") / 1000)
            assert st["max_1s_rms_acceleration"][0] == pytest.approx(run.max(), rel=1e-10)
        else:  # the RMS over all ns samples there are: ns times its square is their sum of squares
            assert ns * st["max_1s_rms_acceleration"][0] ** 2 == pytest.approx(np.sum(a**2), rel=1e-10)
        Y, _, A = modal_response(b, np.arange(ns) * DT, q.T)
        np.testing.assert_allclose(a, A @ phi[0], rtol=0, atol=1e-10 * np.abs(a).max())


@njit(cache=True, nogil=True, error_model="numpy", fastmath=set())
def _mode_step(er, ei, wr, wi, pr, pi, q0, rr, ri, q1):
    """w <- E w + p q0 + r q1 in real arithmetic, every operation rounded on its own (the
    deck kernel's strict step; complex arithmetic in jitted code would not do: Numba
    compiles its product once per process with the flags of its first user)."""
    return (er * wr - ei * wi) + pr * q0 + rr * q1, (er * wi + ei * wr) + pi * q0 + ri * q1


@njit(cache=True, nogil=True, error_model="numpy", fastmath={"contract"})
def _per_sample_statistics(q, coef, om, xi, Mm, phi_st, nwin, ST, rec):
    """The deck-alone statistics sample by sample, as they were computed before the block
    form (and as the coupled kernel's _station_sample / _station_window compute the HSI
    ones: restated here, since no test imports a kernel module): the modes' exact
    recurrence, then per station the modal sums, peaks, sums of squares, the running-RMS
    ring with its re-summation once per window and the largest running RMS at every
    sample, from the recurrence's coefficients coef (``engine.modal_recurrence``). The same
    compiler flags as the kernel (contraction only)."""
    nm = q.shape[0]
    ns = q.shape[1]
    nst = phi_st.shape[0]
    E = coef[0]
    c0 = coef[1]
    c1 = coef[2]
    lam = coef[3]
    wr = np.zeros(nm)
    wi = np.zeros(nm)
    ring = np.zeros((max(nwin, 1), nst))
    maxw = np.zeros(nst)
    maxa = np.zeros(nst)
    sumw2 = np.zeros(nst)
    suma2 = np.zeros(nst)
    ringsum = np.zeros(nst)
    maxrms = np.zeros(nst)
    ir = 0
    nring = 0
    Y = np.empty(nm)
    A = np.empty(nm)
    for n in range(ns):
        for i in range(nm):
            if n > 0:
                wr[i], wi[i] = _mode_step(
                    E[i].real,
                    E[i].imag,
                    wr[i],
                    wi[i],
                    c0[i].real,
                    c0[i].imag,
                    q[i, n - 1],
                    c1[i].real,
                    c1[i].imag,
                    q[i, n],
                )
            y = wr[i]
            v = lam[i].real * y - lam[i].imag * wi[i]  # Re(lambda w)
            Y[i] = y
            A[i] = q[i, n] / Mm[i] - 2.0 * xi[i] * om[i] * v - om[i] * om[i] * y
        for s in range(nst):
            ws = 0.0
            acc = 0.0
            for i in range(nm):
                ws += phi_st[s, i] * Y[i]
                acc += phi_st[s, i] * A[i]
            if abs(ws) > maxw[s]:
                maxw[s] = abs(ws)
            if abs(acc) > maxa[s]:
                maxa[s] = abs(acc)
            sumw2[s] += ws * ws
            suma2[s] += acc * acc
            if nwin > 0:
                ringsum[s] += acc * acc - ring[ir, s]
                ring[ir, s] = acc * acc
            if rec.shape[0] > 0:
                rec[n, 2 * s] = ws
                rec[n, 2 * s + 1] = acc
        if nwin > 0:
            ir = ir + 1 if ir + 1 < nwin else 0
            nring += 1
            if ir == 0:
                for s in range(nst):
                    tot = 0.0
                    for k in range(nwin):
                        tot += ring[k, s]
                    ringsum[s] = tot
            if nring >= nwin:
                for s in range(nst):
                    r = math.sqrt(max(ringsum[s], 0.0) / nwin)
                    if r > maxrms[s]:
                        maxrms[s] = r
    for s in range(nst):
        ST[s, 0] = maxw[s]
        ST[s, 1] = maxa[s]
        ST[s, 2] = sumw2[s]
        ST[s, 3] = suma2[s]
        ST[s, 4] = ringsum[s]
        ST[s, 5] = maxrms[s]
        ST[s, 6] = ns
    return nring


def _reference_statistics(ST, nring, nwin):
    """The per-sample reference's rows as engine.station_statistics reports them."""
    maxw, maxa, sumw2, suma2, ringsum, maxrms, n = ST.T
    nsamp = np.maximum(n, 1.0)
    return {
        "peak_acceleration": maxa,
        "max_1s_rms_acceleration": np.sqrt(ringsum / nring) if 0 < nring < nwin else maxrms,
        "rms_acceleration": np.sqrt(suma2 / nsamp),
        "peak_displacement": maxw,
        "rms_displacement": np.sqrt(sumw2 / nsamp),
    }


@pytest.mark.parametrize("nm, nst", [(1, 1), (2, 3), (3, 2), (4, 2), (5, 1), (7, 2)])
def test_block_statistics_equal_the_per_sample_ones_bitwise(nm, nst):
    """engine.deck_response computes the modes and the station statistics in blocks of
    samples (the modes three at a time, a short last group repeating its last mode; the
    largest running RMS as the root of the largest ring sum): on random loads it must
    give bitwise the numbers of the per-sample computation, for runs shorter and longer
    than a block and than the window, windows that do and do not divide the block, no
    window at all, and with the time series recorded or not (exact equality: the same
    floating-point operations in the same order, nothing to tolerate)."""
    rng = np.random.default_rng(100 * nm + nst)
    om = 2 * np.pi * rng.uniform(1.0, 20.0, nm)
    xi = rng.uniform(0.005, 0.05, nm)
    Mm = rng.uniform(1e4, 1e5, nm)
    phi = np.ascontiguousarray(rng.uniform(-1.0, 1.0, (nst, nm)))
    # the recurrence's coefficients as the engine makes them (NumPy): the reference checks
    # the block form of the recurrence and of the statistics, not the coefficients
    coef = engine.modal_recurrence(om, xi, Mm, DT)
    for ns in (1, 255, 256, 257, 3001):
        q = rng.normal(size=(nm, ns)) * 1e3
        q[:, : ns // 10] = 0.0  # the deck at rest before the first load, as in a crowd
        for nwin in (0, 1, 7, 250, 1000, 3500):
            for series in (False, True):
                st, rec = engine.deck_response(q, DT, om, xi, Mm, phi, nwin, series)
                ST = np.zeros((nst, 7))
                ref_rec = np.zeros((ns if series else 0, 2 * nst))
                nring = _per_sample_statistics(q, coef, om, xi, Mm, phi, nwin, ST, ref_rec)
                ref = _reference_statistics(ST, nring, nwin)
                for k, v in ref.items():
                    assert np.array_equal(st[k], v), (ns, nwin, series, k, st[k], v)
                if series:
                    assert np.array_equal(rec, ref_rec), (ns, nwin)


# ------------------------------------------------------------------ physics of the pairing
@pytest.mark.slow
def test_heavy_deck_hsi_equals_the_footfall_moving_load():
    """A deck 10^4 times heavier and stiffer (the same frequencies, a motion 10^4 times
    smaller) leaves the walkers on rigid ground: the HSI response must be the footfall
    moving load's. One walker: to 5e-4 (what remains is the start transient the periodic
    footfall leaves out). A crowd of about 30 walkers (literature population, 30 s):
    RMS acceleration to 0.5 %, peaks to 3 % (each walker's first steps on the deck still
    carry the start transient, which the periodic footfall leaves out, and a peak of a sum
    of walkers is sensitive to it)."""
    b = paper_bridge(3)
    heavy = SimplySupportedBeam(b.span, b.bending_stiffness * 1e4, b.mass_per_length * 1e4, 0.02, 3)
    one = simulate_crowd(
        CrowdSpec(PAPER_PEDESTRIAN_POPULATION, ExplicitArrivals([0.0]), 1.0),
        bridge=heavy,
        solver=SOLVER,
        seed=0,
        time_series=False,
    )
    for k in ("peak_acceleration", "rms_acceleration", "peak_displacement", "max_1s_rms_acceleration"):
        np.testing.assert_allclose(one[k].values, one[f"{k}_moving_force"].values, rtol=5e-4)
    crowd = simulate_crowd(
        CrowdSpec(LITERATURE_POPULATION, PoissonArrivals.from_density(0.5, 2.0, 1.3), 30.0),
        bridge=heavy,
        solver=SOLVER,
        seed=3,
        time_series=False,
    )
    assert int(crowd["n_pedestrians"]) >= 20
    np.testing.assert_allclose(
        crowd["rms_acceleration"].values, crowd["rms_acceleration_moving_force"].values, rtol=5e-3
    )
    np.testing.assert_allclose(
        crowd["peak_acceleration"].values, crowd["peak_acceleration_moving_force"].values, rtol=3e-2
    )


def test_paired_models_leave_every_hsi_value_bitwise_unchanged():
    """The paired models draw from their own stream: a realization's HSI statistics are the
    same bits with and without them."""
    arr = PoissonArrivals.from_density(0.5, 2.0, 1.3)
    seed = np.random.SeedSequence(17, spawn_key=(3,))
    with_ = simulate_crowd_statistics(
        CrowdSpec(LITERATURE_POPULATION, arr, 15.0),
        bridge=paper_bridge(2),
        solver=SOLVER,
        seed=np.random.default_rng(seed),
    )
    without = simulate_crowd_statistics(
        CrowdSpec(LITERATURE_POPULATION, arr, 15.0),
        bridge=paper_bridge(2),
        solver=SOLVER,
        seed=np.random.default_rng(seed),
        paired=NO_PAIRED_MODELS,
    )
    assert set(without) < set(with_)
    for k, v in without.items():
        assert np.asarray(v).tobytes() == np.asarray(with_[k]).tobytes(), k
    assert "peak_acceleration_moving_force" in with_ and "mean_dlf1" in with_


def test_paired_seed_is_a_child_of_the_realization_seed():
    s = np.random.SeedSequence(12345, spawn_key=(7,))
    child = paired_seed(np.random.default_rng(s))
    assert child.spawn_key == (7, 1) and child.entropy == 12345
    assert paired_seed(s).spawn_key == (7, 1) and paired_seed(5).spawn_key == (1,)
    # a Generator's stream is not touched by deriving the child
    g = np.random.default_rng(s)
    paired_seed(g)
    assert g.random() == np.random.default_rng(s).random()


def test_unknown_model_names_are_refused_with_the_allowed_ones():
    with pytest.raises(ValueError, match=r"paired model = 'footfall'.*moving_force, harmonic_load"):
        PairedModels(("footfall",))
    with pytest.raises(ValueError, match=r"harmonic_load = 'eurocode'.*hivoss, setra, young2001"):
        PairedModels(harmonic_load="eurocode")


def test_harmonic_model_amplitudes():
    a, ph = harmonic_amplitudes("setra", [1.8, 2.0])
    np.testing.assert_array_equal(a, [[0.4, 0.1, 0.1]] * 2)
    np.testing.assert_allclose(ph, [0.0, np.pi / 2, np.pi / 2])
    y, _ = harmonic_amplitudes("young2001", [1.8, 3.0])
    # Young (2001): DLF1 = 0.37 (f - 0.95) capped at 0.5; DLF2 at the second harmonic's frequency
    np.testing.assert_allclose(y[:, 0], [0.37 * 0.85, 0.5])
    np.testing.assert_allclose(y[0, 1], 0.054 + 0.0044 * 3.6)


def test_crowd_dataset_carries_the_paired_series_and_the_walkers_dlf():
    ds = simulate_crowd(
        CrowdSpec(LITERATURE_POPULATION, PoissonArrivals.from_density(0.4, 2.0, 1.3), 8.0),
        bridge=paper_bridge(2),
        solver=SOLVER,
        seed=2,
    )
    for m in ("moving_force", "harmonic_load"):
        a = ds[f"acceleration_{m}"]
        assert a.dims == ("time", "station") and np.all(np.isfinite(a.values))
        # the series and the stored peak are the same numbers
        np.testing.assert_allclose(np.abs(a.values).max(axis=0), ds[f"peak_acceleration_{m}"].values, rtol=1e-12)
    ok = ds["status"].values != 2
    assert np.all(np.isfinite(ds["dlf1"].values[ok])) and np.all(np.isnan(ds["dlf1"].values[~ok]))
    assert float(ds["mean_dlf1"]) == pytest.approx(np.nanmean(ds["dlf1"].values), rel=1e-12)


_HISTORY_CHILD = r"""
import sys, numpy as np
from numba import njit
if sys.argv[1] != "plain":
    fm = {"strict": set(), "fast": True}[sys.argv[1]]

    @njit(error_model="numpy", fastmath=fm)
    def first(a, b):  # complex products and quotients, compiled before the deck kernel
        return (a * b + a / b).real

    first(1.0 + 2.0j, 3.0 - 1.0j)
from hsi_crowd.kernel import engine
rng = np.random.default_rng(7)
om = 2 * np.pi * np.array([2.1, 5.3, 9.7]); xi = np.array([0.01, 0.02, 0.015]); Mm = np.array([4e4, 3e4, 2e4])
phi = rng.uniform(-1, 1, (2, 3)); q = rng.normal(size=(3, 4000)) * 1e3
st, rec = engine.deck_response(q, 1e-3, om, xi, Mm, phi, 1000, True)
np.save(sys.argv[2], np.concatenate([rec.ravel()] + [np.ravel(v) for v in st.values()]))
"""


@pytest.mark.slow
def test_deck_response_does_not_depend_on_what_the_process_compiled_before(tmp_path):
    """Fresh compiles of the deck kernel (each process its own, empty Numba cache) after a
    function with complex arithmetic compiled with other fast-math flags, and with none:
    bitwise the same numbers. (Numba compiles its complex product and quotient once per
    process, with the flags of their first user; the deck kernel used to multiply complex
    numbers, and its last bits then depended on the process's history: a lateral kernel's
    strict complex arithmetic compiled first changed them.)"""
    import os
    import subprocess
    import sys

    out = {}
    for first in ("plain", "strict", "fast"):
        env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / f"numba_{first}"))
        f = tmp_path / f"{first}.npy"
        p = subprocess.run(
            [sys.executable, "-c", _HISTORY_CHILD, first, str(f)], env=env, capture_output=True, text=True, timeout=600
        )
        assert p.returncode == 0, p.stderr[-2000:]
        out[first] = np.load(f)
    assert np.array_equal(out["plain"], out["strict"])
    assert np.array_equal(out["plain"], out["fast"])
