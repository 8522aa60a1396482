"""Packing walkers and a modal deck into the kernel's arrays, and one call of the kernel.

Shared by the single-walker API (:mod:`hsi_crowd.simulation`) and the crowd API
(:mod:`hsi_crowd.crowd_sim`): a crowd of one is literally the same call.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from . import _kernel as K
from .solver import SolverSettings, check_time_step

__all__ = ["WalkerArrays", "KernelResult", "run_walkers", "deck_arrays"]


@dataclass(frozen=True)
class WalkerArrays:
    """Per-walker float64 arrays (SI, radians), sorted by arrival time.

    x0, z0, ud0 give the start on the periodic gait: stance foot and COM at x0,
    apex height z0, horizontal speed ud0.
    """

    mass: np.ndarray
    k_leg: np.ndarray
    leg_length: np.ndarray
    c_leg: np.ndarray
    theta0: np.ndarray
    energy: np.ndarray
    arrival: np.ndarray
    x0: np.ndarray
    z0: np.ndarray
    ud0: np.ndarray

    @property
    def n(self) -> int:
        return int(self.mass.size)


@dataclass(frozen=True)
class KernelResult:
    t_end: float
    PD: np.ndarray
    PI: np.ndarray
    ST: np.ndarray
    counters: np.ndarray
    events: np.ndarray
    rec_t: np.ndarray
    rec_st: np.ndarray
    rec_yv: np.ndarray
    rec_n: np.ndarray
    rec_p: np.ndarray
    Y: np.ndarray
    V: np.ndarray
    n_modes: int
    n_steps: int
    X: np.ndarray  # [4, N] final u, z, u', z' of every walker
    run_seconds: float  # wall time spent in the compiled kernel


def deck_arrays(bridge, span):
    """(omega, xi, modal_mass, shape_kind, table, span) for a bridge or rigid ground (None)."""
    if bridge is None:
        e = np.zeros(0)
        return e, e, e, K.SHAPE_SINE, np.zeros((0, 2)), float(span)
    om, xi, mm, kind, tab, sp = bridge.kernel_arrays()
    return (np.ascontiguousarray(om, float), np.ascontiguousarray(xi, float),
            np.ascontiguousarray(mm, float), int(kind), np.ascontiguousarray(tab, float), float(sp))


# RK4 only: from this many walkers on the deck, a walker's gait event is handled by
# re-integrating that walker alone through it (and correcting the deck), not the whole
# system (see hsi_crowd._kernel, "Numerical scheme"); below it the whole crowd is
# integrated to each event. The cost of an event is then O(1) instead of O(walkers).
REPAIR_FROM = 32


def run_walkers(walkers: WalkerArrays, bridge, span: float, solver: SolverSettings,
                stations=(), record_every: int = 0, record_walker: int = -1,
                event_capacity: int = 0, rms_window: float = 1.0, check_dt: bool = True,
                n_steps: int | None = None, kernel=None, extra_counters: int = 0,
                repair_from: int = REPAIR_FROM) -> KernelResult:
    """Run the kernel for walkers on a bridge (or rigid ground of length ``span`` if None).

    record_every: keep time series every that many steps (0: none). ``n_steps`` caps
    the grid steps (default: long enough for every walker to cross). ``kernel`` is
    the module holding ``run`` (default :mod:`hsi_crowd._kernel`; benchmarks pass a
    candidate); ``extra_counters`` lengthens the counter array for its diagnostics.
    ``repair_from``: walkers on the deck from which RK4 repairs events walker by walker
    (1: always; a huge number: never).
    """
    K_ = K if kernel is None else kernel
    om, xi, mm, kind, tab, span = deck_arrays(bridge, span)
    nm = om.size
    n = walkers.n
    if check_dt:
        leg_om = np.sqrt(2.0 * walkers.k_leg / walkers.mass) if n else np.zeros(0)
        labels = [f"mode {i + 1}" for i in range(nm)] + ["the walker's two-leg spring frequency"] * n
        check_time_step(solver, np.concatenate([om, leg_om]), labels)
    PD = np.zeros((K.NPD, n))
    PI = np.zeros((K.NPI, n), np.int64)
    PD[K.P_MASS] = walkers.mass
    PD[K.P_K] = walkers.k_leg
    PD[K.P_L0] = walkers.leg_length
    PD[K.P_C] = walkers.c_leg
    PD[K.P_COS] = np.cos(walkers.theta0)
    PD[K.P_SIN] = np.sin(walkers.theta0)
    PD[K.P_E0] = walkers.energy
    PD[K.P_T_ARRIVE] = walkers.arrival
    PD[K.P_X0] = walkers.x0
    PD[K.P_Z0] = walkers.z0
    PD[K.P_UD0] = walkers.ud0
    PD[K.A_T_END] = np.nan
    PD[K.A_X_END] = np.nan
    PHI = np.zeros((2, nm, max(n, 1)))
    X = np.zeros((4, max(n, 1)))
    Y = np.zeros(nm)
    V = np.zeros(nm)
    stations = np.atleast_1d(np.asarray(stations, float))
    nst = stations.size
    if nm:
        phi_st = np.ascontiguousarray(bridge.mode_shapes(stations).T) if nst else np.zeros((0, nm))
    else:
        phi_st = np.zeros((nst, 0))
    ST = np.zeros((K.NST, nst))
    nwin = int(round(rms_window / solver.dt)) if nst else 0
    ring = np.zeros((nwin, nst))
    # duration: last arrival plus a generous crossing time at half the slowest speed
    if n:
        path = span + np.max(-walkers.x0) + 5.0
        t_need = float(np.max(walkers.arrival)) + 2.0 * path / max(float(np.min(walkers.ud0)), 0.2) + 5.0
    else:
        t_need = 1.0
    t_need = min(t_need, float(np.max(walkers.arrival, initial=0.0)) + solver.t_max)
    if n_steps is None:
        n_steps = int(math.ceil(t_need / solver.dt)) + 1
    if record_every > 0:
        n_rec = n_steps // record_every + 2
    else:
        n_rec = 0
        record_every = n_steps + 10
    rec_t = np.zeros(n_rec)
    rec_st = np.zeros((n_rec, 2 * nst))
    rec_yv = np.zeros((n_rec, 3 * nm))
    rec_n = np.zeros(n_rec)
    rec_p = np.zeros((n_rec if record_walker >= 0 else 0, K.NRP))
    EV = np.zeros((event_capacity, K.NEV))
    C = np.zeros(K.NC + int(extra_counters), np.int64)
    t0 = time.perf_counter()
    t_end = K_.run(solver.dt, n_steps, solver.integrator_code, solver.control_code, om, xi, mm, kind,
                  tab, span, PD, PI, PHI, X, Y, V, phi_st, ST, ring, int(record_every), rec_t, rec_st,
                  rec_yv, rec_n, int(record_walker), rec_p, EV, C, False, int(repair_from))
    run_seconds = time.perf_counter() - t0
    nr = int(C[K.C_NREC])
    ne = int(C[K.C_NEV])
    # runs shorter than the RMS window: the RMS over what there is
    if nst and C[K.C_NRING] < nwin and C[K.C_NRING] > 0:
        ST[K.ST_MAXRMS] = np.sqrt(ST[K.ST_RINGSUM] / C[K.C_NRING])
    return KernelResult(t_end=float(t_end), PD=PD, PI=PI, ST=ST, counters=C, events=EV[:ne],
                        rec_t=rec_t[:nr], rec_st=rec_st[:nr], rec_yv=rec_yv[:nr], rec_n=rec_n[:nr],
                        rec_p=rec_p[:nr], Y=Y, V=V, n_modes=nm, n_steps=int(C[K.C_STEPS]), X=X[:, :n],
                        run_seconds=run_seconds)
