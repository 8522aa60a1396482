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
from hsi_crowd.kernel._kernel import (  # noqa: E402
    ST_MAXA,
    ST_MAXRMS,
    ST_MAXW,
    ST_N,
    ST_RINGSUM,
    ST_SUMA2,
    ST_SUMW2,
)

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
    # each profile's last nonzero sample: the zeros after toe-off (about half of a
    # profile sized for the longest step) add nothing
    last = np.empty(prof.shape[0], np.int64)
    for r in range(prof.shape[0]):
        j = nj - 1
        while j >= 0 and prof[r, j] == 0.0:
            j -= 1
        last[r] = j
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
        # (g[m] = 0 from m = last - j0 + 1 on: both of its samples are zeros)
        m_end = min(nj - 1 - j0, ns - n0, last[prof_row[f]] - j0 + 1)
        if m_end <= 0:
            continue
        # (views from the offsets: an index n0 + m of unknown sign would carry Numba's
        # negative-index wraparound, which stops the vectoriser)
        pa = prof[prof_row[f], j0 : j0 + m_end]
        pb = prof[prof_row[f], j0 + 1 : j0 + 1 + m_end]
        # the interpolated force -F = (1 - w) pa + w pb into three modes at a time (one
        # pass over the profile for them), else mode by mode; a mode whose shape is 0
        # at the foot is skipped
        i = 0
        while i + 3 <= nm and phi[f, i] != 0.0 and phi[f, i + 1] != 0.0 and phi[f, i + 2] != 0.0:
            p0 = phi[f, i]
            p1 = phi[f, i + 1]
            p2 = phi[f, i + 2]
            q0 = q[i, n0 : n0 + m_end]
            q1 = q[i + 1, n0 : n0 + m_end]
            q2 = q[i + 2, n0 : n0 + m_end]
            for m in range(m_end):
                g = (1.0 - w) * pa[m] + w * pb[m]
                q0[m] -= p0 * g
                q1[m] -= p1 * g
                q2[m] -= p2 * g
            i += 3
        for k in range(i, nm):
            p = phi[f, k]
            if p == 0.0:
                continue
            qv = q[k, n0 : n0 + m_end]
            for m in range(m_end):
                qv[m] -= p * ((1.0 - w) * pa[m] + w * pb[m])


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


_SBLK = 256  # samples of a block of modal_statistics: the modes first, then the stations


@njit(cache=True, nogil=True, error_model="numpy", fastmath=set())
def _mode_step(er, ei, wr, wi, pr, pi, q0, rr, ri, q1):
    """One sample of a mode's exact recurrence, w <- E w + p q0 + r q1 (E, p, r, w complex,
    the loads q0, q1 real), in real arithmetic, compiled strictly (fastmath set explicitly
    empty, so that no caller's flags are inherited, and LLVM inlines it with its own flags):
    every product and sum rounded on its own, the same numbers in any process. (Numba's
    complex product is a helper compiled once per process with the fast-math flags of its
    first user, so written as ``E * w + p * q0`` the last bits depended on what the process
    had compiled before: a lateral kernel's strict complex arithmetic compiled first gave
    other numbers than a fresh process.)"""
    return (er * wr - ei * wi) + pr * q0 + rr * q1, (er * wi + ei * wr) + pi * q0 + ri * q1


@njit(cache=True, nogil=True, error_model="numpy", fastmath=_FM)
def modal_statistics(q, coef, om, xi, Mm, phi_st, nwin, ST, rec):
    """Integrate the modes under the loads q (n_modes, n_samples) from rest, and the
    station statistics of every grid sample into ST (NST, n_stations).

    Exact for a load piecewise linear between the samples: with
    lambda = -xi om + i om_d, w_{n+1} = E w_n + c (I0 q_n + I1 q_{n+1}), E = e^{lambda dt},
    c = 1 / (i M om_d), I0 = E/lambda - (E - 1)/(lambda^2 dt),
    I1 = (E - 1)/(lambda^2 dt) - 1/lambda (coef: the rows E, c I0, c I1, lambda per mode,
    complex, from ``engine.modal_recurrence``); Y = Re w, Y' = Re(lambda w),
    Y'' = q / M - 2 xi om Y' - om^2 Y. Station s: w_s = sum_i phi_st[s, i] Y_i, a_s the
    same of Y''. Running RMS over nwin samples (a ring with exact re-summation once
    per window); before the first full window ST_MAXRMS stays 0 and ST_RINGSUM, ST_N
    let the caller take the RMS of what there is. rec (n_samples, 2 n_stations), when
    it has rows, receives (w_s, a_s) per sample.

    The statistics are those of the coupled kernel's per-sample update
    (hsi_crowd.kernel._kernel._station_sample and _station_window), computed in blocks of
    _SBLK samples: the modes' recurrence for the block, then per station the modal sums
    in loops over the block's samples and the sums of squares and the ring in one loop
    in sample order (the same operations in the same order: bitwise the same numbers).
    The largest running RMS is the square root of the largest ring sum (sqrt(x / nwin)
    is monotone in x, also rounded), taken once at the end.
    """
    nm = q.shape[0]
    ns = q.shape[1]
    nst = phi_st.shape[0]
    # (no complex arithmetic here: Numba compiles complex products, divisions and exp once
    # per process, with the fast-math flags of whichever function needed them first, so
    # their last bits depended on what the process had compiled before, seen as cached
    # copies that disagreed with fresh ones. The coefficients come from NumPy, the
    # recurrence is written out in real arithmetic by _mode_step.)
    Er, Ei = coef[0].real.copy(), coef[0].imag.copy()
    c0r, c0i = coef[1].real.copy(), coef[1].imag.copy()
    c1r, c1i = coef[2].real.copy(), coef[2].imag.copy()
    lam = coef[3]
    wre = np.zeros(nm)
    wim = np.zeros(nm)
    kv = np.empty(nm)
    ky = np.empty(nm)
    for i in range(nm):
        kv[i] = 2.0 * xi[i] * om[i]
        ky[i] = om[i] * om[i]
    nr = max(nwin, 1)
    ring = np.zeros((nst, nr))
    # per station: peaks, sums of squares, running sum, largest running sum
    mw = np.zeros(nst)
    ma = np.zeros(nst)
    sw = np.zeros(nst)
    sa = np.zeros(nst)
    rs = np.zeros(nst)
    mr = np.zeros(nst)
    record = rec.shape[0] > 0
    Y = np.empty((nm, _SBLK))
    A = np.empty((nm, _SBLK))
    Z = np.empty((nm, _SBLK))  # Im w
    Wb = np.empty((nst, _SBLK))
    Ab = np.empty((nst, _SBLK))
    A2 = np.empty(_SBLK)
    ir0 = 0  # ring slot of the block's first sample
    for b0 in range(0, ns, _SBLK):
        nb = min(_SBLK, ns - b0)
        # the recurrence, three modes at a time (independent chains interleaved; a short
        # last group repeats its last mode), then the accelerations in vectorised loops
        for g in range(0, nm, 3):
            ia = g
            ib = min(g + 1, nm - 1)
            ic = min(g + 2, nm - 1)
            ear, eai, ebr, ebi, ecr, eci = Er[ia], Ei[ia], Er[ib], Ei[ib], Er[ic], Ei[ic]
            par, pai, pbr, pbi, pcr, pci = c0r[ia], c0i[ia], c0r[ib], c0i[ib], c0r[ic], c0i[ic]
            rar, rai, rbr, rbi, rcr, rci = c1r[ia], c1i[ia], c1r[ib], c1i[ib], c1r[ic], c1i[ic]
            qa = q[ia, b0 : b0 + nb]
            qb = q[ib, b0 : b0 + nb]
            qc = q[ic, b0 : b0 + nb]
            war, wai, wbr, wbi, wcr, wci = wre[ia], wim[ia], wre[ib], wim[ib], wre[ic], wim[ic]
            m0 = 0
            if b0 == 0:  # from rest
                Y[ia, 0], Y[ib, 0], Y[ic, 0] = war, wbr, wcr
                Z[ia, 0], Z[ib, 0], Z[ic, 0] = wai, wbi, wci
                m0 = 1
            elif nb > 0:  # (the block's first sample from the last of the one before)
                war, wai = _mode_step(ear, eai, war, wai, par, pai, q[ia, b0 - 1], rar, rai, qa[0])
                wbr, wbi = _mode_step(ebr, ebi, wbr, wbi, pbr, pbi, q[ib, b0 - 1], rbr, rbi, qb[0])
                wcr, wci = _mode_step(ecr, eci, wcr, wci, pcr, pci, q[ic, b0 - 1], rcr, rci, qc[0])
                Y[ia, 0], Y[ib, 0], Y[ic, 0] = war, wbr, wcr
                Z[ia, 0], Z[ib, 0], Z[ic, 0] = wai, wbi, wci
                m0 = 1
            for m in range(m0, nb):
                war, wai = _mode_step(ear, eai, war, wai, par, pai, qa[m - 1], rar, rai, qa[m])
                wbr, wbi = _mode_step(ebr, ebi, wbr, wbi, pbr, pbi, qb[m - 1], rbr, rbi, qb[m])
                wcr, wci = _mode_step(ecr, eci, wcr, wci, pcr, pci, qc[m - 1], rcr, rci, qc[m])
                Y[ia, m], Y[ib, m], Y[ic, m] = war, wbr, wcr
                Z[ia, m], Z[ib, m], Z[ic, m] = wai, wbi, wci
            wre[ia], wre[ib], wre[ic] = war, wbr, wcr
            wim[ia], wim[ib], wim[ic] = wai, wbi, wci
        for i in range(nm):
            lr = lam[i].real
            li = lam[i].imag
            M = Mm[i]
            k1 = kv[i]
            k2 = ky[i]
            qi = q[i, b0 : b0 + nb]
            Yi = Y[i]
            Zi = Z[i]
            Ai = A[i]
            for m in range(nb):
                v = lr * Yi[m] - li * Zi[m]  # Re(lambda w)
                Ai[m] = qi[m] / M - k1 * v - k2 * Yi[m]
        for s in range(nst):
            Ws = Wb[s]
            As = Ab[s]
            for m in range(nb):
                Ws[m] = 0.0
                As[m] = 0.0
            for i in range(nm):
                p = phi_st[s, i]
                Yi = Y[i]
                Ai = A[i]
                for m in range(nb):
                    Ws[m] += p * Yi[m]
                    As[m] += p * Ai[m]
            x = mw[s]
            z = ma[s]
            for m in range(nb):
                x = max(x, abs(Ws[m]))
                z = max(z, abs(As[m]))
            mw[s] = x
            ma[s] = z
            if record:
                for m in range(nb):
                    rec[b0 + m, 2 * s] = Ws[m]
                    rec[b0 + m, 2 * s + 1] = As[m]
        # sums of squares and the running ring in one pass, two stations at a time
        # (independent chains). The coupled kernel's a^2 has three uses (sum, ring sum,
        # ring), so none of them is contracted into a fused multiply-add: here too
        # (without a window, a^2 is stored for that); w^2 has one use and is contracted
        # there and here.
        if nwin > 0:
            for s in range(0, nst, 2):
                t = min(s + 1, nst - 1)  # (a last odd station is run twice, alike)
                Ws, As, rg = Wb[s], Ab[s], ring[s]
                Wt, At, rh = Wb[t], Ab[t], ring[t]
                x, z, r, rm = sw[s], sa[s], rs[s], mr[s]
                x1, z1, r1, rm1 = sw[t], sa[t], rs[t], mr[t]
                ir = ir0
                for m in range(nb):
                    x += Ws[m] * Ws[m]
                    x1 += Wt[m] * Wt[m]
                    a2 = As[m] * As[m]
                    b2 = At[m] * At[m]
                    z += a2
                    z1 += b2
                    r += a2 - rg[ir]
                    r1 += b2 - rh[ir]
                    rg[ir] = a2
                    rh[ir] = b2
                    ir += 1
                    if ir == nwin:
                        ir = 0
                        r = 0.0
                        r1 = 0.0
                        for k in range(nwin):
                            r += rg[k]
                            r1 += rh[k]
                    if b0 + m + 1 >= nwin:
                        rm = max(rm, r)
                        rm1 = max(rm1, r1)
                sw[t], sa[t], rs[t], mr[t] = x1, z1, r1, rm1
                sw[s], sa[s], rs[s], mr[s] = x, z, r, rm
        else:
            for s in range(nst):
                Ws = Wb[s]
                As = Ab[s]
                x = sw[s]
                z = sa[s]
                for m in range(nb):
                    x += Ws[m] * Ws[m]
                    a2 = As[m] * As[m]
                    A2[m] = a2
                    z += a2
                sw[s] = x
                sa[s] = z
        if nwin > 0:
            ir0 = (ir0 + nb) % nwin
    for s in range(nst):
        ST[ST_MAXW, s] = mw[s]
        ST[ST_MAXA, s] = ma[s]
        ST[ST_SUMW2, s] = sw[s]
        ST[ST_SUMA2, s] = sa[s]
        ST[ST_N, s] = float(ns)
        ST[ST_RINGSUM, s] = rs[s] if nwin > 0 else 0.0
        ST[ST_MAXRMS, s] = math.sqrt(mr[s] / nwin) if nwin > 0 and ns >= nwin else 0.0
    return ns if nwin > 0 else 0
