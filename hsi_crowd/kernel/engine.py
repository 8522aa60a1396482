"""The boundary to the compiled kernel (:mod:`hsi_crowd.kernel._kernel`): packing and decoding.

Everything else in the package speaks in named quantities; this module alone knows
the kernel's packed rows. It packs :class:`~hsi_crowd.crowd.walkers.Walkers` and a modal deck
into the kernel's arrays, calls it, and turns what comes back into named outcomes:

* :func:`run_walkers` -> :class:`Run`: every walker's outcome (:class:`WalkerOutcomes`:
  crossed or stumbled and why, step frequency and length, speed, control work and
  forces), the station statistics, the counters, the event log and the records;
* :func:`find_gaits`, :func:`refine_gaits`, :func:`apex_map`, :func:`apex_maps`: the periodic gait on
  rigid ground as structured arrays with named fields (:data:`GAIT_DTYPE`);
* :func:`footfalls`: a walker's rigid-ground footfall and its load factors;
* :func:`footfall_modal_loads`, :func:`harmonic_modal_loads`, :func:`deck_response`: the
  deck alone under prescribed loads (:mod:`hsi_crowd.kernel._deck_kernel`, the paired models).

Shared by the single-walker API (:mod:`hsi_crowd.simulate.walk`) and the crowd API
(:mod:`hsi_crowd.simulate.crowd`): a crowd of one is literally the same call.
"""

from __future__ import annotations

import enum
import hashlib
import math
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hsi_crowd.crowd.walkers import Walkers
from hsi_crowd.kernel import _deck_kernel as DKL
from hsi_crowd.kernel import _kernel as K
from hsi_crowd.model.solver import SolverSettings, check_time_step

__all__ = [
    "Run",
    "WalkerOutcomes",
    "Events",
    "Counters",
    "Records",
    "run_walkers",
    "deck_arrays",
    "GaitPhase",
    "StumbleReason",
    "EventKind",
    "GAIT_DTYPE",
    "GAIT_STABLE",
    "GAIT_NONE",
    "GAIT_UNSTABLE",
    "find_gaits",
    "refine_gaits",
    "apex_map",
    "apex_maps",
    "footfalls",
    "empty_gaits",
    "G",
    "N_SCAN",
    "WALKER_RECORD_WIDTH",
    "KERNEL_FINGERPRINT",
    "REPAIR_FROM",
    "footfall_modal_loads",
    "harmonic_modal_loads",
    "deck_response",
    "modal_recurrence",
    "station_statistics",
    "event_on_step",
    "locate_event_on_step",
]

G = K.G  # [m/s^2] the gravitational acceleration compiled into the kernel
#: fingerprint of the compiled kernel's source: part of the key of every table cached on
#: disk from kernel results (gait and reach tables), so that a changed kernel never
#: reads tables an older one built
KERNEL_FINGERPRINT = hashlib.sha1(Path(K.__file__).read_bytes()).hexdigest()[:16]
#: values in one recorded walker row (state, forces, phase), for memory estimates
WALKER_RECORD_WIDTH = K.NRP
#: z0 samples of the periodic-gait bracket scan (:func:`find_gaits`)
N_SCAN = 24


class GaitPhase(enum.IntEnum):
    """A walker's phase in the recorded time series (``gait_phase``)."""

    SINGLE_SUPPORT = K.PH_SINGLE
    DOUBLE_SUPPORT = K.PH_DOUBLE
    CROSSED = K.PH_DONE
    STUMBLED = K.PH_STUMBLED


class StumbleReason(enum.IntEnum):
    """Why a walker stumbled (``stumble_reason``; MODEL.md 6 and :mod:`hsi_crowd.kernel._kernel`)."""

    NONE = K.R_NONE
    COM_TOO_LOW = K.R_LOW
    STOPPED = K.R_STOPPED
    TOOK_OFF = K.R_TAKEOFF
    FLIGHT = K.R_FLIGHT
    NO_SWING_CLEARANCE = K.R_CLEARANCE
    TIMEOUT = K.R_TIMEOUT


class EventKind(enum.IntEnum):
    """Kinds of the event log (``event_kind``)."""

    TOUCH_DOWN = K.EV_TD
    TOE_OFF = K.EV_TO
    STUMBLE = K.EV_STUMBLE
    LEFT_DECK = K.EV_DONE
    MID_STANCE = K.EV_VLO
    START = K.EV_START


# ---- the periodic gait ------------------------------------------------------------
#: Fields of a gait result (one per walker), all float64: apex height [m], stability
#: slope [-], step time [s], step length [m], apex speed [m/s], z' residual at the apex
#: [m/s], numbers of fixed points and of stable ones, status (GAIT_*), touch-down and
#: toe-off times after the apex [s]. In the kernel's row order.
_GAIT = {
    K.GR_Z0: "apex_height",
    K.GR_SLOPE: "stability_slope",
    K.GR_STEP_TIME: "step_time",
    K.GR_STEP_LENGTH: "step_length",
    K.GR_APEX_SPEED: "apex_speed",
    K.GR_ZD_RESIDUAL: "z_velocity_residual",
    K.GR_N_FIXED: "n_fixed_points",
    K.GR_N_STABLE: "n_stable",
    K.GR_STATUS: "status",
    K.GR_T_TD: "td_time",
    K.GR_T_TO: "to_time",
}
GAIT_DTYPE = np.dtype([(_GAIT[i], np.float64) for i in range(K.NGR)])
# (sizes of the result rows, read once: benchmarks route the engine to other kernel builds)
_NAM, _NFF, _NX = K.NAM, K.NFF, K.NX
GAIT_STABLE, GAIT_NONE, GAIT_UNSTABLE = K.GAIT_OK, K.GAIT_NONE, K.GAIT_UNSTABLE
_APEX = {
    K.AM_Z: "apex_height",
    K.AM_ZD: "z_velocity",
    K.AM_UD: "speed",
    K.AM_STEP_TIME: "step_time",
    K.AM_STEP_LENGTH: "step_length",
    K.AM_T_TD: "td_time",
    K.AM_T_TO: "to_time",
    K.AM_STATUS: "status",
    K.AM_UD0: "start_speed",
}


def empty_gaits(n: int) -> np.ndarray:
    """``n`` gait results without a gait (NaN, status GAIT_NONE)."""
    g = np.full((n, len(GAIT_DTYPE)), np.nan).view(GAIT_DTYPE).reshape(n)
    g["status"] = GAIT_NONE
    return g


def _solver_args(solver: SolverSettings):
    return solver.dt, solver.integrator_code, solver.control_code


def _columns(*arrays):
    return [np.ascontiguousarray(a, dtype=np.float64).reshape(-1) for a in arrays]


def _rigid_ground(task, z0, cols, solver, out, n=0, T_guess=None, F=None):
    """One call of the kernel's rigid-ground entry (:func:`hsi_crowd.kernel._kernel.rigid_ground`)
    for the walkers of ``cols`` (mass, k_leg, leg_length, c_leg, theta0, energy)."""
    nw = cols[0].size
    K.rigid_ground(
        task,
        z0,
        *cols,
        *_solver_args(solver),
        int(n),
        z0 if T_guess is None else T_guess,
        np.zeros((nw, 0)) if F is None else F,
        out,
    )
    return out


def find_gaits(mass, k_leg, leg_length, c_leg, theta0, energy, solver: SolverSettings) -> np.ndarray:
    """The periodic gaits of walkers given by arrays (SI, radians): the bracket scan of
    the apex return map and its refinement (:func:`hsi_crowd.kernel._kernel.find_gait`).
    Returns a structured array of :data:`GAIT_DTYPE`, one per walker."""
    cols = _columns(mass, k_leg, leg_length, c_leg, theta0, energy)
    res = np.zeros((cols[0].size, len(GAIT_DTYPE)))
    _rigid_ground(K.RG_FIND_GAIT, cols[0], cols, solver, res, n=N_SCAN)
    return res.view(GAIT_DTYPE).reshape(-1)


def refine_gaits(z_guess, mass, k_leg, leg_length, c_leg, theta0, energy, solver: SolverSettings) -> np.ndarray:
    """Periodic gaits from apex-height estimates ``z_guess`` [m] (status GAIT_NONE where
    the refinement from the estimate fails; :func:`find_gaits` then searches)."""
    z, *cols = _columns(z_guess, mass, k_leg, leg_length, c_leg, theta0, energy)
    res = np.zeros((z.size, len(GAIT_DTYPE)))
    _rigid_ground(K.RG_REFINE_GAIT, z, cols, solver, res)
    return res.view(GAIT_DTYPE).reshape(-1)


def apex_map(z0, mass, k_leg, leg_length, c_leg, theta0, energy, solver: SolverSettings) -> dict:
    """One step of the apex return map from apex height z0 [m] (scalars, SI): the apex
    height, z' and speed one step later, the step's time and length, touch-down and
    toe-off times, the status (0 ok, 10 + stumble reason, 20 without the energy to
    start) and the start speed."""
    one = apex_maps(*(float(a) for a in (z0, mass, k_leg, leg_length, c_leg, theta0, energy)), solver)
    return {key: float(v[0]) for key, v in one.items()}


def apex_maps(z0, mass, k_leg, leg_length, c_leg, theta0, energy, solver: SolverSettings) -> dict:
    """:func:`apex_map` for walkers given by arrays (one kernel call for all): a dict of
    arrays with apex_map's keys, one value per walker."""
    z, *cols = _columns(z0, mass, k_leg, leg_length, c_leg, theta0, energy)
    out = _rigid_ground(K.RG_APEX_MAP, z, cols, solver, np.zeros((z.size, _NAM)))
    return {_APEX[i]: out[:, i].copy() for i in range(_NAM)}


def footfalls(
    apex_height,
    mass,
    k_leg,
    leg_length,
    c_leg,
    theta0,
    energy,
    step_time,
    solver: SolverSettings,
    n_td: int,
    n_tau: int,
):
    """Rigid-ground footfalls of walkers on their periodic gaits (:func:`hsi_crowd.kernel._kernel.footfall`).

    Returns ``(force, summary)``: force (n, n_tau) [N] of one foot at ``j dt`` after its
    touch-down; summary a dict of arrays: ``t_td`` [s] and ``x_td`` [m] of touch-down
    ``n_td`` after the start, ``contact_time`` [s], ``step_time`` [s], ``step_length`` [m],
    ``status`` (0 ok), ``dlf`` (n, 4) DLF0..DLF3 [-], ``phase`` (n, 3) [rad].
    """
    cols = _columns(apex_height, mass, k_leg, leg_length, c_leg, theta0, energy, step_time)
    n = cols[0].size
    F = np.zeros((n, int(n_tau)))
    out = np.zeros((n, _NFF))
    _rigid_ground(K.RG_FOOTFALL, cols[0], cols[1:7], solver, out, n=n_td, T_guess=cols[7], F=F)
    return F, {
        "t_td": out[:, K.FF_TD].copy(),
        "x_td": out[:, K.FF_XTD].copy(),
        "contact_time": out[:, K.FF_TC].copy(),
        "step_time": out[:, K.FF_T].copy(),
        "step_length": out[:, K.FF_STEP].copy(),
        "status": out[:, K.FF_STATUS].astype(np.int64),
        "dlf": out[:, K.FF_DLF0 : K.FF_DLF3 + 1].copy(),
        "phase": out[:, K.FF_PH1 : K.FF_PH3 + 1].copy(),
    }


# ---- walkers on a deck --------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class WalkerOutcomes:
    """What became of each walker of a run (arrays over the walkers, in their order).

    Step frequency, step length and speed are over the walker's touch-downs on the deck
    (NaN with fewer than two); the control work counts the whole walk, ``..._on_deck``
    while on the deck; forces are maxima (and the mean) while on the deck.
    """

    crossed: np.ndarray  # bool: walked off the far end
    stumbled: np.ndarray  # bool: stumbled, or still walking when the run ended (reason TIMEOUT)
    stumble_reason: np.ndarray  # int8, StumbleReason (NONE where crossed)
    end_time: np.ndarray  # [s] when the walker left or stumbled
    end_x: np.ndarray  # [m] COM position then
    start_time: np.ndarray  # [s] the grid instant the walker started
    n_touchdowns: np.ndarray  # touch-downs of the whole walk
    n_touchdowns_on_deck: np.ndarray  # touch-downs on the deck
    first_touchdown: np.ndarray  # (n, 2) time [s] and position [m] of the first on the deck
    last_touchdown: np.ndarray  # (n, 2) of the last on the deck
    step_frequency: np.ndarray  # [Hz]
    step_length: np.ndarray  # [m]
    speed: np.ndarray  # [m/s]
    time_on_deck: np.ndarray  # [s]
    control_work: np.ndarray  # [J] of the control force, whole walk
    control_work_on_deck: np.ndarray  # [J]
    max_control_force: np.ndarray  # [N] |F_c| on the deck
    mean_control_force: np.ndarray  # [N] time mean of F_c on the deck (NaN if never on it)
    max_grf: np.ndarray  # [N] total vertical ground reaction on the deck
    final_state: np.ndarray  # (n, 4) u [m], z [m], u' [m/s], z' [m/s] at the end


@dataclass(frozen=True, eq=False)
class Events:
    """The event log: one entry per event, in time order per walker."""

    time: np.ndarray  # [s]
    walker: np.ndarray  # int64, the walker's index in the run
    kind: np.ndarray  # int8, EventKind
    x: np.ndarray  # [m] the foot (touch-down, toe-off) or the COM (start, stumble, left the deck)
    leg: np.ndarray  # int8, the foot slot (0, 1) of a touch-down or toe-off; the stumble reason of a stumble

    def __len__(self) -> int:
        return int(self.time.size)


@dataclass(frozen=True)
class Counters:
    """Work of a run."""

    steps: int  # grid steps
    pedestrian_steps: int  # grid steps x walkers on the deck
    events_located: int  # gait events located inside a step
    newton_failures: int  # Newmark iterations that did not converge
    root_failures: int  # event instants left above the residual tolerance
    events_lost: int  # events beyond the log's capacity (not logged)
    max_event_residual: float = math.nan  # [m] largest |g| at a located event (diagnostics only)
    polish_substeps: int = -1  # Newton polish substeps (diagnostics only)


@dataclass(frozen=True, eq=False)
class Records:
    """Time series kept every ``record_every`` grid steps (empty without)."""

    time: np.ndarray  # [s]
    displacement: np.ndarray  # (nt, n_stations) [m]
    acceleration: np.ndarray  # (nt, n_stations) [m/s^2]
    n_on_deck: np.ndarray  # (nt,) walkers on the deck
    modal_displacement: np.ndarray  # (nt, n_modes) [m]
    modal_velocity: np.ndarray  # (nt, n_modes) [m/s]
    modal_acceleration: np.ndarray  # (nt, n_modes) [m/s^2]
    walker: dict | None  # the recorded walker's series (see _walker_record), None without


@dataclass(frozen=True, eq=False)
class Run:
    """One run of the kernel, decoded."""

    t_end: float  # [s] time reached
    n_steps: int
    n_modes: int
    outcomes: WalkerOutcomes
    stations: dict  # statistic name -> (n_stations,) array (see station_statistics)
    counters: Counters
    events: Events
    records: Records
    modal_displacement: np.ndarray  # (n_modes,) [m] at the end
    modal_velocity: np.ndarray  # (n_modes,) [m/s] at the end
    run_seconds: float  # wall time in the compiled kernel


def deck_arrays(bridge, span):
    """(omega, xi, modal_mass, shape_kind, table, span) for a bridge or rigid ground (None)."""
    if bridge is None:
        e = np.zeros(0)
        return e, e, e, K.SHAPE_SINE, np.zeros((0, 2)), float(span)
    if getattr(bridge, "direction", "vertical") != "vertical":  # lateral models: hsi_crowd.lateral
        from ..errors import ParameterError

        raise ParameterError(
            "bridge",
            f"{type(bridge).__name__} with direction {bridge.direction!r} (-): the "
            "vertical simulation needs a vertical modal model",
        )
    om, xi, mm, kind, tab, sp = bridge.kernel_arrays()
    return (
        np.ascontiguousarray(om, float),
        np.ascontiguousarray(xi, float),
        np.ascontiguousarray(mm, float),
        int(kind),
        np.ascontiguousarray(tab, float),
        float(sp),
    )


# RK4 only: from this many walkers on the deck, a walker's gait event is handled by
# re-integrating that walker alone through it (and correcting the deck), not the whole
# system (see hsi_crowd.kernel._kernel, "Numerical scheme"); below it the whole crowd is
# integrated to each event. The cost of an event is then O(1) instead of O(walkers).
REPAIR_FROM = 32
_KERNEL_INPUTS = (
    "mass",
    "k_leg",
    "leg_length",
    "damping_ratio",
    "theta0",
    "energy",
    "arrival",
    "apex_height",
    "apex_speed",
)


def _pack(walkers: Walkers, x0, Kx=K):
    for name in _KERNEL_INPUTS:
        bad = ~np.isfinite(getattr(walkers, name))
        if bad.any():
            raise ValueError(
                f"{name} of walker {int(np.flatnonzero(bad)[0])} = {getattr(walkers, name)[bad][0]!r}: "
                "the kernel walks walkers with finite parameters and a periodic gait "
                "(Walkers.accepted_walkers())"
            )
    n = walkers.n
    PD = np.zeros((Kx.NPD, n))
    PD[Kx.P_MASS] = walkers.mass
    PD[Kx.P_K] = walkers.k_leg
    PD[Kx.P_L0] = walkers.leg_length
    PD[Kx.P_C] = walkers.c_leg
    PD[Kx.P_COS] = np.cos(walkers.theta0)
    PD[Kx.P_SIN] = np.sin(walkers.theta0)
    PD[Kx.P_E0] = walkers.energy
    PD[Kx.P_T_ARRIVE] = walkers.arrival
    PD[Kx.P_X0] = x0
    PD[Kx.P_Z0] = walkers.apex_height
    PD[Kx.P_UD0] = walkers.apex_speed
    PD[Kx.A_T_END] = np.nan
    PD[Kx.A_X_END] = np.nan
    return PD, np.zeros((Kx.NPI, n), np.int64)


def run_walkers(
    walkers: Walkers,
    bridge,
    span: float,
    solver: SolverSettings,
    stations=(),
    record_every: int = 0,
    record_walker: int = -1,
    event_capacity: int = 0,
    rms_window: float = 1.0,
    check_dt: bool = True,
    n_steps: int | None = None,
    kernel=None,
    extra_counters: int = 0,
    repair_from: int = REPAIR_FROM,
) -> Run:
    """Run the kernel for walkers on a bridge (or rigid ground of length ``span`` if None).

    ``walkers`` need finite parameters and gaits (:meth:`Walkers.accepted_walkers`), sorted
    by arrival; each starts at :meth:`Walkers.start_x` (``solver.approach_steps`` of its
    steps before the deck unless ``x0`` says otherwise). record_every: keep time series
    every that many steps (0: none); record_walker: the walker whose own series to keep
    (-1: none). ``n_steps`` caps the grid steps (default: long enough for every walker to
    cross). ``kernel`` is the module holding ``run`` (default :mod:`hsi_crowd.kernel._kernel`;
    benchmarks pass a candidate); ``extra_counters`` > 0 asks it for diagnostics.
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
    x0 = walkers.start_x(solver.approach_steps)
    PD, PI = _pack(walkers, x0, K_)
    PHI = np.zeros((2, nm, max(n, 1)))
    X = np.zeros((_NX, max(n, 1)))
    Y = np.zeros(nm)
    V = np.zeros(nm)
    stations = np.atleast_1d(np.asarray(stations, float))
    nst = stations.size
    if nm:
        phi_st = np.ascontiguousarray(bridge.mode_shapes(stations).T) if nst else np.zeros((0, nm))
    else:
        phi_st = np.zeros((nst, 0))
    ST = np.zeros((K_.NST, nst))
    nwin = int(round(rms_window / solver.dt)) if nst else 0
    ring = np.zeros((nwin, nst))
    # duration: last arrival plus a generous crossing time at half the slowest speed
    if n:
        path = span + np.max(-x0) + 5.0
        t_need = float(np.max(walkers.arrival)) + 2.0 * path / max(float(np.min(walkers.apex_speed)), 0.2) + 5.0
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
    rec_p = np.zeros((n_rec if record_walker >= 0 else 0, K_.NRP))
    EV = np.zeros((event_capacity, K_.NEV))
    C = np.zeros(K_.NC + (2 if extra_counters else 0), np.int64)  # two more: the kernel's diagnostics
    opts = (
        float(solver.dt),
        int(n_steps),
        int(solver.integrator_code),
        int(solver.control_code),
        int(record_every),
        int(record_walker),
        False,
        int(repair_from),
    )
    t0 = time.perf_counter()
    t_end = K_.run(
        opts,
        (om, xi, mm, tab),
        int(kind),
        float(span),
        (PD, PI, PHI, X),
        Y,
        V,
        (phi_st, ST, ring),
        (rec_t, rec_st, rec_yv, rec_n, rec_p),
        EV,
        C,
    )
    run_seconds = time.perf_counter() - t0
    nr = int(C[K_.C_NREC])
    ne = int(C[K_.C_NEV])
    records = Records(
        time=rec_t[:nr],
        displacement=rec_st[:nr, 0 : 2 * nst : 2],
        acceleration=rec_st[:nr, 1 : 2 * nst : 2],
        n_on_deck=rec_n[:nr],
        modal_displacement=rec_yv[:nr, :nm],
        modal_velocity=rec_yv[:nr, nm : 2 * nm],
        modal_acceleration=rec_yv[:nr, 2 * nm :],
        walker=_walker_record(rec_p[:nr], K_) if record_walker >= 0 else None,
    )
    ev = EV[:ne]
    events = Events(
        time=ev[:, K_.E_T].copy(),
        walker=ev[:, K_.E_PED].astype(np.int64),
        kind=ev[:, K_.E_KIND].astype(np.int8),
        x=ev[:, K_.E_X].copy(),
        leg=ev[:, K_.E_SLOT].astype(np.int8),
    )
    diag = C.size > K_.NC
    counters = Counters(
        steps=int(C[K_.C_STEPS]),
        pedestrian_steps=int(C[K_.C_PEDSTEPS]),
        events_located=int(C[K_.C_EVENTS_LOCATED]),
        newton_failures=int(C[K_.C_NEWTON_FAIL]),
        root_failures=int(C[K_.C_ROOT_FAIL]),
        events_lost=int(C[K_.C_EV_LOST]),
        max_event_residual=float(C[K_.NC]) * 1e-18 if diag else math.nan,
        polish_substeps=int(C[K_.NC + 1]) if diag else -1,
    )
    return Run(
        t_end=float(t_end),
        n_steps=int(C[K_.C_STEPS]),
        n_modes=nm,
        outcomes=_outcomes(PD, PI, X[:, :n], K_),
        stations=station_statistics(ST, int(C[K_.C_NRING]), nwin, K_),
        counters=counters,
        events=events,
        records=records,
        modal_displacement=Y,
        modal_velocity=V,
        run_seconds=run_seconds,
    )


def _outcomes(PD, PI, X, Kx=K) -> WalkerOutcomes:
    """The walkers' outcomes from the kernel's per-walker rows (the step-frequency formula's one place)."""
    ntd = PD[Kx.A_NTD_DECK]
    tdeck = PD[Kx.A_TDECK]
    with np.errstate(invalid="ignore", divide="ignore"):
        f = np.where(ntd >= 2, (ntd - 1) / (PD[Kx.A_T_LAST] - PD[Kx.A_T_FIRST]), np.nan)
        ls = np.where(ntd >= 2, (PD[Kx.A_X_LAST] - PD[Kx.A_X_FIRST]) / (ntd - 1), np.nan)
        fmean = np.where(tdeck > 0, PD[Kx.A_FSUM] / tdeck, np.nan)
    crossed = PI[Kx.I_PHASE] == Kx.PH_DONE
    return WalkerOutcomes(
        crossed=crossed,
        stumbled=PI[Kx.I_PHASE] == Kx.PH_STUMBLED,
        stumble_reason=PI[Kx.I_REASON].astype(np.int8),
        end_time=PD[Kx.A_T_END].copy(),
        end_x=PD[Kx.A_X_END].copy(),
        start_time=PD[Kx.A_T_START].copy(),
        n_touchdowns=PD[Kx.A_NTD].astype(np.int64),
        n_touchdowns_on_deck=ntd.astype(np.int64),
        first_touchdown=np.column_stack([PD[Kx.A_T_FIRST], PD[Kx.A_X_FIRST]]),
        last_touchdown=np.column_stack([PD[Kx.A_T_LAST], PD[Kx.A_X_LAST]]),
        step_frequency=f,
        step_length=ls,
        speed=f * ls,
        time_on_deck=tdeck.copy(),
        control_work=PD[Kx.A_W_CTRL].copy(),
        control_work_on_deck=PD[Kx.A_W_CTRL_DECK].copy(),
        max_control_force=PD[Kx.A_FMAX].copy(),
        mean_control_force=fmean,
        max_grf=PD[Kx.A_GRF_MAX].copy(),
        final_state=X.T.copy(),
    )


def station_statistics(ST, nring, nwin, Kx=K) -> dict:
    """Peak, maximum 1 s running RMS and RMS of acceleration, peak and RMS displacement per
    station, from the kernels' rows ST after ``nring`` samples of a ``nwin``-sample window
    (a run shorter than the window: the RMS over the samples there are)."""
    nsamp = np.maximum(ST[Kx.ST_N], 1.0)
    if 0 < nring < nwin:
        max_rms = np.sqrt(ST[Kx.ST_RINGSUM] / nring)
    else:
        max_rms = ST[Kx.ST_MAXRMS].copy()
    return {
        "peak_acceleration": ST[Kx.ST_MAXA].copy(),
        "max_1s_rms_acceleration": max_rms,
        "rms_acceleration": np.sqrt(ST[Kx.ST_SUMA2] / nsamp),
        "peak_displacement": ST[Kx.ST_MAXW].copy(),
        "rms_displacement": np.sqrt(ST[Kx.ST_SUMW2] / nsamp),
    }


def _walker_record(rp, Kx=K) -> dict:
    """The recorded walker's series: COM position, velocity, acceleration [m, m/s, m/s^2],
    ground reactions of the two foot slots [N], control force [N], energy [J], foot
    positions [m], gait phase (GaitPhase) and stance leg (-1 before the first step)."""
    return {
        "com_x": rp[:, Kx.RP_U].copy(),
        "com_z": rp[:, Kx.RP_Z].copy(),
        "com_vx": rp[:, Kx.RP_UD].copy(),
        "com_vz": rp[:, Kx.RP_ZD].copy(),
        "com_ax": rp[:, Kx.RP_UDD].copy(),
        "com_az": rp[:, Kx.RP_ZDD].copy(),
        "control_force": rp[:, Kx.RP_FC].copy(),
        "energy": rp[:, Kx.RP_E].copy(),
        "grf": rp[:, [Kx.RP_GRF0, Kx.RP_GRF1]],
        "foot_x": rp[:, [Kx.RP_X0, Kx.RP_X1]],
        "gait_phase": rp[:, Kx.RP_PHASE].astype(np.int8),
        "stance_leg": np.nan_to_num(rp[:, Kx.RP_LEAD], nan=-1).astype(np.int8),
    }


# ---- the deck alone under prescribed loads (the paired force models) ------------------
def footfall_modal_loads(q, dt, t_td, profile_row, phi, profiles):
    """Add footfalls to the modal loads ``q`` (n_modes, n_samples) [N] in place: footfall f
    touches down at ``t_td[f]`` [s] (sorted), its foot's mode shapes ``phi[f]``, with the
    force profile ``profiles[profile_row[f]]`` [N] sampled at ``j dt`` after touch-down."""
    DKL.footfall_loads(
        q,
        float(dt),
        np.ascontiguousarray(t_td, float),
        np.ascontiguousarray(profile_row, np.int64),
        np.ascontiguousarray(phi, float),
        np.ascontiguousarray(profiles, float),
    )


def harmonic_modal_loads(q, dt, *, weight, frequency, phase, t0, t_on, t_off, x0, speed, alphas, phases, deck, span):
    """Add harmonic walking forces ``-W (1 + sum_h alpha_h sin(h theta - phi_h))``,
    ``theta = 2 pi f (t - t0) + psi``, to the modal loads ``q`` in place: per walker its
    weight W [N], step frequency f [Hz], phase psi [rad], t0 [s], on the deck from t_on to
    t_off [s] moving from x0 [m] at ``speed`` [m/s]; ``alphas`` (n, n_h) [-] and ``phases``
    (n_h,) [rad] the harmonics; ``deck`` = (shape kind, table) of bridge.kernel_arrays()."""
    cols = {
        DKL.H_W: weight,
        DKL.H_F: frequency,
        DKL.H_PSI: phase,
        DKL.H_T0: t0,
        DKL.H_TON: t_on,
        DKL.H_TOFF: t_off,
        DKL.H_X0: x0,
        DKL.H_V: speed,
    }
    n = np.asarray(weight).size
    P = np.zeros((n, DKL.NH))
    for c, v in cols.items():
        P[:, c] = v
    kind, tab = deck
    DKL.harmonic_loads(
        q,
        float(dt),
        P,
        np.ascontiguousarray(alphas, float),
        np.ascontiguousarray(phases, float),
        int(kind),
        np.ascontiguousarray(tab, float),
        float(span),
    )


def modal_recurrence(om, xi, Mm, dt):
    """Coefficients of the modes' exact recurrence for loads linear between samples dt [s]
    apart: rows E = e^(lambda dt), c I0, c I1 and lambda = -xi om + i om_d, one column per
    mode (om [rad/s], xi [-], Mm [kg]), with c = 1 / (i M om_d),
    I0 = E / lambda - (E - 1) / (lambda^2 dt), I1 = (E - 1) / (lambda^2 dt) - 1 / lambda.

    Computed with NumPy, whose complex arithmetic is fixed code: in a jitted function the
    last bits of complex division and exp depended on what the process had compiled before
    (Numba compiles them once per process, with the fast-math flags of their first user)."""
    om, xi, Mm = (np.asarray(a, float) for a in (om, xi, Mm))
    wd = om * np.sqrt(1.0 - xi * xi)
    la = -xi * om + 1j * wd
    e = np.exp(la * dt)
    i0 = e / la - (e - 1.0) / (la * la * dt)
    i1 = (e - 1.0) / (la * la * dt) - 1.0 / la
    c = 1.0 / (1j * Mm * wd)
    return np.ascontiguousarray(np.stack([e, c * i0, c * i1, la]))


# ---- the event search on a step's interpolant -------------------------------------
def _event_args(event, h, u_ends, z_ends, leg_length, theta0, foot_x, deck_ends, bridge, span, foot_shapes):
    kind = EventKind(event)
    if kind not in (EventKind.TOUCH_DOWN, EventKind.TOE_OFF, EventKind.MID_STANCE):
        raise ValueError(f"event {kind!r}: the kernel locates touch-downs, toe-offs and mid-stances")
    u = np.asarray(u_ends, float).reshape(2, 3)
    z = np.asarray(z_ends, float).reshape(2, 3)
    wk = np.zeros(K.NWK)
    wk[[K.WK_U0, K.WK_UD0, K.WK_UDD0, K.WK_U1, K.WK_UD1, K.WK_UDD1]] = u.ravel()
    wk[[K.WK_Z0, K.WK_ZD0, K.WK_ZDD0, K.WK_Z1, K.WK_ZD1, K.WK_ZDD1]] = z.ravel()
    wk[K.WK_L0] = leg_length
    wk[K.WK_SIN] = math.sin(theta0)
    wk[K.WK_COS] = math.cos(theta0)
    wk[K.WK_XF] = foot_x
    om, _, _, shape, tab, sp = deck_arrays(bridge, math.inf if span is None else span)
    ends = np.zeros((6, om.size)) if bridge is None else np.asarray(deck_ends, float).reshape(6, om.size)
    pt = np.zeros((om.size, 1)) if foot_shapes is None else np.asarray(foot_shapes, float).reshape(om.size, 1)
    return int(kind), float(h), wk, tuple(np.ascontiguousarray(e) for e in ends), om.size, shape, tab, sp, pt


def event_on_step(
    theta,
    event,
    h,
    u_ends,
    z_ends,
    leg_length,
    theta0,
    foot_x=0.0,
    deck_ends=None,
    bridge=None,
    span=None,
    foot_shapes=None,
):
    """The kernel's event function g [m] of one walker on the quintic Hermite interpolant
    of a step of h [s] at the fraction ``theta`` of the step, and its slope dg/dtheta [m].

    ``u_ends``, ``z_ends``: (value, first, second time derivative) at the step's start and
    end, shape (2, 3) [m, m/s, m/s^2]; ``deck_ends``: the modes' (Y, V, A) at the start and
    end, shape (6, n_modes); ``foot_x``: the trailing foot (toe-off) or the stance foot
    (mid-stance) [m]; ``foot_shapes``: the modes' shapes at the trailing foot (toe-off);
    ``bridge`` None is rigid ground (of length ``span`` [m], default unbounded).
    The event is EventKind.TOUCH_DOWN (swing-leg tip over the deck), TOE_OFF (l0 minus the
    trailing leg's length) or MID_STANCE (the stance foot minus u); g crosses from > 0 to
    <= 0 at the event. This is the function the kernel's event search iterates on."""
    args = _event_args(event, h, u_ends, z_ends, leg_length, theta0, foot_x, deck_ends, bridge, span, foot_shapes)
    ev, h, wk, (Y0, V0, A0, Y1, V1, A1), nm, shape, tab, sp, pt = args
    g, gp = K._g_interp(ev, float(theta), h, wk, Y0, V0, A0, Y1, V1, A1, nm, shape, tab, sp, pt, 0)
    return float(g), float(gp)


def locate_event_on_step(
    event, h, u_ends, z_ends, leg_length, theta0, foot_x=0.0, deck_ends=None, bridge=None, span=None, foot_shapes=None
):
    """The kernel's event search over one step (arguments as :func:`event_on_step`):
    (theta, slope), the fraction of the step at which g crosses from > 0 to <= 0 on the
    interpolant (|g| < 1e-13 m there) and dg/dtheta [m] there; theta = -1 when the
    interpolant shows no such crossing over the step."""
    args = _event_args(event, h, u_ends, z_ends, leg_length, theta0, foot_x, deck_ends, bridge, span, foot_shapes)
    ev, h, wk, (Y0, V0, A0, Y1, V1, A1), nm, shape, tab, sp, pt = args
    th, gp = K._locate(ev, h, wk, Y0, V0, A0, Y1, V1, A1, nm, shape, tab, sp, pt, 0, 0.0, 1.0)
    return float(th), float(gp)


def deck_response(q, dt, om, xi, Mm, phi_st, nwin, time_series=False):
    """The modes under the modal loads ``q`` (n_modes, n_samples) [N] from rest, exact for
    loads linear between samples; returns (station statistics as :func:`station_statistics`,
    with the running RMS over ``nwin`` samples; the stations' (n_samples, 2 n_stations)
    displacements and accelerations interleaved if ``time_series``, else None)."""
    nst = phi_st.shape[0]
    ST = np.zeros((K.NST, nst))  # the coupled kernel's rows: the deck kernel shares its statistics
    rec = np.zeros((q.shape[1] if time_series else 0, 2 * nst))
    coef = modal_recurrence(om, xi, Mm, float(dt))
    nring = DKL.modal_statistics(q, coef, om, xi, Mm, phi_st, int(nwin), ST, rec)
    return station_statistics(ST, nring, nwin), (rec if time_series else None)
