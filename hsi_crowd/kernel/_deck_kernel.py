"""Compiled loops of the deck alone under prescribed moving loads (no interaction).

Section 1: layout constants. Section 2: numba-accelerated functions over plain arrays.

These serve the paired force models of a crowd realization (:mod:`hsi_crowd.simulate.paired`):
the same walkers, as forces that do not feel the deck. Nothing here calls a jitted
function of another file (Numba's cache checks only the file of the function it
compiles), validates, draws random numbers or allocates results for the user.

* :func:`footfall_loads` adds the modal loads of footfalls: each a force history
  ``F(tau)`` sampled at ``tau = j dt`` after its touch-down, applied at a fixed foot
  position from an off-grid touch-down instant.
* :func:`harmonic_loads` adds the modal loads of harmonic walking forces
  ``-W (1 + sum_h alpha_h sin(h theta - phi_h))``, ``theta = 2 pi f (t - t0) + psi``,
  moving at constant speed over the deck.
* :func:`modal_statistics` integrates the modes under those loads with the exact
  recurrence for a force piecewise linear between grid samples (the Duhamel integral
  with the analytic first-order-hold coefficients, as :func:`hsi_crowd.simulate.moving_force.
  modal_response`) and accumulates the station statistics the coupled kernel keeps
  (peaks, sums of squares, the 1 s running RMS), optionally recording the stations'
  time series.
"""

import math

import numpy as np
from numba import njit

# ----------------------------------------------------------------------------------
# Section 1: layout
# ----------------------------------------------------------------------------------
# rows of the station statistics and their update: the coupled kernel's own (absolute
# import: kernel copies load from files)
from hsi_crowd.kernel._kernel import NST, _station_sample, _station_window  # noqa: E402

# mode-shape kinds (= hsi_crowd.model.bridge.SHAPE_SINE / SHAPE_TABLE)
SHAPE_SINE, SHAPE_TABLE = 0, 1
# columns of the harmonic walkers' parameter array
H_W, H_F, H_PSI, H_T0, H_TON, H_TOFF, H_X0, H_V = range(8)
NH = 8

_FM = {"contract"}


# ----------------------------------------------------------------------------------
# Section 2: numba-accelerated functions
# ----------------------------------------------------------------------------------
@njit(cache=True, nogil=True, error_model="numpy", fastmath=_FM)
def footfall_loads(q, dt, t_td, prof_row, phi, prof):
    """Add footfalls to the modal loads q (n_modes, n_samples) [N].

    Footfall f touches down at t_td[f] [s] and pushes the deck down with the force
    profile prof[prof_row[f], j] [N, ground reaction on the walker, up positive] at
    tau = j dt after touch-down, linearly interpolated; its foot's mode shapes are
    phi[f, :]. A grid sample n gets -F(n dt - t_td) phi (the deck's load).
    """
    nm = q.shape[0]
    ns = q.shape[1]
    nj = prof.shape[1]
    g = np.empty(nj)
    for f in range(t_td.shape[0]):
        r = t_td[f] / dt
        n0 = int(math.ceil(r))
        if n0 >= ns:
            continue
        # tau / dt = n - r = (n - n0) + (n0 - r): one interpolation weight per footfall
        j0 = 0
        w = n0 - r  # in [0, 1)
        if n0 < 0:
            j0 = -n0
            n0 = 0
        m_end = min(nj - 1 - j0, ns - n0)
        if m_end <= 0:
            continue
        # (views from the offsets: an index n0 + m of unknown sign would carry Numba's
        # negative-index wraparound, which stops the vectoriser)
        pa = prof[prof_row[f], j0 : j0 + m_end]
        pb = prof[prof_row[f], j0 + 1 : j0 + 1 + m_end]
        for m in range(m_end):
            g[m] = (1.0 - w) * pa[m] + w * pb[m]
        for i in range(nm):
            p = phi[f, i]
            if p == 0.0:
                continue
            qv = q[i, n0 : n0 + m_end]
            for m in range(m_end):
                qv[m] -= p * g[m]


_BLK = 512  # samples of a block of harmonic_loads: rotations from per-walker tables


@njit(cache=True, nogil=True, error_model="numpy", fastmath=_FM)
def _rotation_table(out, r, dphi):
    """out[r, 0, m] = cos(m dphi), out[r, 1, m] = sin(m dphi) for m < _BLK, by rotation
    (rounding grows like m eps: ~1e-13 at the block's end)."""
    c = math.cos(dphi)
    s = math.sin(dphi)
    a = 1.0
    b = 0.0
    for m in range(out.shape[2]):
        out[r, 0, m] = a
        out[r, 1, m] = b
        a, b = a * c - b * s, b * c + a * s


@njit(cache=True, nogil=True, error_model="numpy", fastmath=_FM)
def harmonic_loads(q, dt, P, alphas, phases, kind, tab, span):
    """Add harmonic walking loads to the modal loads q (n_modes, n_samples) [N].

    Walker w (row of P, columns H_*): weight W [N], step frequency f [Hz], phase psi
    [rad] at time t0 [s]; on the deck from t_on to t_off [s], at x = x0 + v (t - t0)
    [m]. Its vertical force on the deck is
    -W (1 + sum_h alphas[w, h] sin((h + 1) theta - phases[h])),
    theta = 2 pi f (t - t0) + psi (the static part included). Mode shapes: sines
    sin(i pi x / L) (kind SHAPE_SINE), else linear interpolation in tab (n_modes,
    n_grid) over [0, span]; zero off the deck.

    Walker by walker, in blocks of _BLK samples: every sine of the block is
    Im(e^{i a_0} e^{i m da}) with its exact value at the block's first sample and a
    per-walker table of e^{i m da}, so each sample costs two multiply-adds per harmonic
    and per mode, in loops that vectorise (one array written each).
    """
    nm = q.shape[0]
    ns = q.shape[1]
    nh = alphas.shape[1]
    ht = np.empty((nh, 2, _BLK))
    mt = np.empty((nm, 2, _BLK))
    hb = np.empty((nh, 2))
    mb = np.empty((nm, 2))
    F = np.empty(_BLK)
    ng = tab.shape[1]
    sine = kind == SHAPE_SINE
    for w in range(P.shape[0]):
        Wt = P[w, H_W]
        f = P[w, H_F]
        t0 = P[w, H_T0]
        x0 = P[w, H_X0]
        v = P[w, H_V]
        psi = P[w, H_PSI]
        na = max(int(math.ceil(P[w, H_TON] / dt)), 0)
        nb = min(int(math.floor(P[w, H_TOFF] / dt)), ns - 1)
        if nb < na:
            continue
        dth = 2.0 * math.pi * f * dt
        for h in range(nh):
            _rotation_table(ht, h, (h + 1) * dth)
        if sine:
            for i in range(nm):
                _rotation_table(mt, i, (i + 1) * math.pi * v * dt / span)
        for b0 in range(na, nb + 1, _BLK):
            nbk = min(_BLK, nb + 1 - b0)
            tb = b0 * dt - t0
            th = 2.0 * math.pi * f * tb + psi
            # alpha_h sin(h theta_b + h m dth - phi_h) = Im(alpha_h e^{i(h theta_b - phi_h)} e^{i h m dth})
            for h in range(nh):
                a = (h + 1) * th - phases[h]
                hb[h, 0] = -Wt * alphas[w, h] * math.sin(a)  # times cos(h m dth)
                hb[h, 1] = -Wt * alphas[w, h] * math.cos(a)  # times sin(h m dth)
            for m in range(nbk):
                F[m] = -Wt
            for h in range(nh):
                c0 = hb[h, 0]
                c1 = hb[h, 1]
                for m in range(nbk):
                    F[m] += c0 * ht[h, 0, m] + c1 * ht[h, 1, m]
            if sine:
                ax = math.pi * (x0 + v * tb) / span
                for i in range(nm):
                    mb[i, 0] = math.sin((i + 1) * ax)
                    mb[i, 1] = math.cos((i + 1) * ax)
                for i in range(nm):
                    s0 = mb[i, 0]
                    s1 = mb[i, 1]
                    # (a view: an index b0 + m would carry the negative-index wraparound)
                    qv = q[i, b0 : b0 + nbk]
                    for m in range(nbk):
                        qv[m] += F[m] * (s0 * mt[i, 0, m] + s1 * mt[i, 1, m])
            else:
                for m in range(nbk):
                    x = x0 + v * ((b0 + m) * dt - t0)
                    x = min(max(x, 0.0), span)
                    pos = x / span * (ng - 1)
                    i0 = min(int(pos), ng - 2)
                    fr = pos - i0
                    for i in range(nm):
                        q[i, b0 + m] += F[m] * (tab[i, i0] * (1.0 - fr) + tab[i, i0 + 1] * fr)


@njit(cache=True, nogil=True, error_model="numpy", fastmath=_FM)
def modal_statistics(q, dt, om, xi, Mm, phi_st, nwin, ST, rec):
    """Integrate the modes under the loads q (n_modes, n_samples) from rest, and the
    station statistics of every grid sample into ST (NST, n_stations).

    Exact for a load piecewise linear between the samples: with
    lambda = -xi om + i om_d, w_{n+1} = E w_n + c (I0 q_n + I1 q_{n+1}), E = e^{lambda dt},
    c = 1 / (i M om_d), I0 = E/lambda - (E - 1)/(lambda^2 dt),
    I1 = (E - 1)/(lambda^2 dt) - 1/lambda; Y = Re w, Y' = Re(lambda w),
    Y'' = q / M - 2 xi om Y' - om^2 Y. Station s: w_s = sum_i phi_st[s, i] Y_i, a_s the
    same of Y''. Running RMS over nwin samples (a ring with exact re-summation once
    per window); before the first full window ST_MAXRMS stays 0 and ST_RINGSUM, ST_N
    let the caller take the RMS of what there is. rec (n_samples, 2 n_stations), when
    it has rows, receives (w_s, a_s) per sample.
    """
    nm = q.shape[0]
    ns = q.shape[1]
    nst = phi_st.shape[0]
    E = np.empty(nm, np.complex128)
    c0 = np.empty(nm, np.complex128)
    c1 = np.empty(nm, np.complex128)
    lam = np.empty(nm, np.complex128)
    w = np.zeros(nm, np.complex128)
    for i in range(nm):
        wd = om[i] * math.sqrt(1.0 - xi[i] * xi[i])
        la = complex(-xi[i] * om[i], wd)
        e = np.exp(la * dt)
        i0 = e / la - (e - 1.0) / (la * la * dt)
        i1 = (e - 1.0) / (la * la * dt) - 1.0 / la
        c = 1.0 / (1j * Mm[i] * wd)
        lam[i] = la
        E[i] = e
        c0[i] = c * i0
        c1[i] = c * i1
    ring = np.zeros((max(nwin, 1), nst))
    top = np.zeros(nst)  # the ring sums whose running RMS was taken (see _station_window)
    ir = 0
    nring = 0
    record = rec.shape[0] > 0
    for s in range(nst):
        for r in range(NST):
            ST[r, s] = 0.0
    Y = np.empty(nm)
    A = np.empty(nm)
    for n in range(ns):
        for i in range(nm):
            if n > 0:
                w[i] = E[i] * w[i] + c0[i] * q[i, n - 1] + c1[i] * q[i, n]
            y = w[i].real
            v = (lam[i] * w[i]).real
            Y[i] = y
            A[i] = q[i, n] / Mm[i] - 2.0 * xi[i] * om[i] * v - om[i] * om[i] * y
        for s in range(nst):
            ws, acc = _station_sample(ST, ring, ir, s, nwin, phi_st, Y, A, nm)
            if record:
                rec[n, 2 * s] = ws
                rec[n, 2 * s + 1] = acc
        if nwin > 0:
            ir = ir + 1 if ir + 1 < nwin else 0
            nring += 1
            _station_window(ST, ring, ir, nring, nwin, nst, top)
    return nring
