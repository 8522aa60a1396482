"""Compiled kernels: walkers on a modal deck, advanced together with a fixed time step.

Section 1: layout constants (named rows of the packed arrays).
Section 2: numba-accelerated functions over plain float64/int64 arrays.

Nothing here validates, allocates results for the user, draws random numbers or
knows about xarray; :mod:`hsi_crowd.simulate.walk`, :mod:`hsi_crowd.model.gait` and
:mod:`hsi_crowd.simulate.crowd` do that (through :mod:`hsi_crowd.kernel.engine`, the one client) and call :func:`run`.

All jitted code lives in this one file on purpose: Numba's on-disk cache checks
only the file of the function it compiles, so a caller in another file would keep a
stale copy of an edited callee.

Numerical scheme
----------------
The state (modal coordinates and velocities of the deck; position and velocity of
every walker's centre of mass) is advanced over fixed grid steps ``dt`` by one of

* ``INT_RK4``: classical fourth-order Runge-Kutta (default);
* ``INT_NEWMARK``: implicit Newmark, average acceleration (gamma = 1/2,
  beta = 1/4), solved by modified Newton-Raphson iterations with the iteration
  matrix frozen at the start of the step (diagonal for the modes, the 2x2 leg
  tangent for each walker) - the paper's scheme.

Gait events (touch-down, toe-off) are located *inside* the step. After each step
(or the remainder of a step after an event) every walker's event function is
checked for a change of sign from > 0 to <= 0 (touch-down only while the COM is
descending). Where it changed, the instant is estimated on the quintic Hermite
interpolant of the interval (positions, velocities and accelerations of the walker
and of the modes at both ends; the accelerations at the end are the next step's
first stage), by Newton's method on the interpolant's exact slope, started from the
secant of the ends and kept in the bracket (to |g| < 1e-13 m). The
whole system is then
integrated from the start to that instant (one substep; if the event function
there is further than 1e-11 m from zero, the instant is corrected by Newton steps
with the interpolant's slope and the substep redone), the contact is switched, and
the rest of the step is integrated, checked again, and so on: several walkers'
events in one step are handled in time order. The leg forces are continuous at
both events (the leading leg lands at rest length with no damping, the trailing
leg leaves at rest length with no damping), so this keeps each scheme's order; the
event residual (<= 1e-11 m) makes the landing leg's force jump at most
k_leg * 1e-11 m (~2e-7 N). Stumbles and leaving the deck are checked at the grid
points.

That costs a whole-crowd integration per event, and events come at a rate
proportional to the crowd: O(walkers^2) per step. With RK4 and ``n_repair`` or more
walkers on the deck (``engine.REPAIR_FROM``, 32: the measured break-even) events are
instead *repaired walker by walker*: the whole system takes the grid step with
every contact as at its start; each walker whose event function changed sign is
then integrated again alone (see :func:`_repair`): its own deck response as the step
took it is recomputed and removed from the deck's motion, the rest of that motion
(smooth over the step) is prescribed by its quintic Hermite interpolant, and the
walker is integrated together with its own deck response by RK4 substeps to each
event (Newton-polished), through the switch and to the end of the step. The deck's
end state is corrected by the difference of the walker's two responses (the modal
equations are linear, so this is exact for the deck up to RK4's own error). What is
left is that the other walkers' stages saw the deck before the correction: an
O(dt^4) term per event, measured 1000x below the scheme's own error at 1 ms (one
walker: fourth order as before; tests/validation/analytic/test_event_repair.py). An event then costs
O(1): 1.2x faster at 100 walkers, 3-3.7x at 1000.

Performance layout: :func:`run` keeps the walkers on the deck in a compact
structure of arrays (swap-removal when one leaves) and calls :func:`_steps` for
the grid steps between arrivals and departures, where the number of walkers is
constant. There the evaluation of the whole system is written once, as a few
simple loops over the walkers that LLVM vectorises (both legs branch-free through
a double-support weight, the feet's mode shapes cached at touch-down, at most four
arrays written per loop so that the runtime alias checks stay few, and those
checks are hoisted to the entry of :func:`_steps`); below ``_NVEC`` walkers a
fused scalar loop is used instead. Crowds of up to ``_S`` walkers on a 3-mode deck take
one pass per support range instead (:func:`_evaluate_flat`: the deck under the feet, the
legs and the RK4 update together), over rows of the fixed length ``_S`` indexed at that
compile-time stride, which lets LLVM prove them independent without runtime checks. In repair mode the slots are ordered by support
(:func:`_partition` on entry of :func:`_steps`, :func:`_keep_split` after repaired
events): the walkers in double support first, and the slots from a boundary fixed for the
whole call (so that those alias checks stay hoisted) hold walkers in single support only,
which take the stance leg alone. The order of the slots enters only the sums over them
(the modal loads, the repairs' deck corrections): a crowd's results then differ from
those of another slot order at the rounding level (5.8e-13 relative at most over 50
Setra class III realizations). One walker (RK4) takes its event-free steps in
:func:`_walker_steps`, a function of its own with the walker's state in registers
(the same operations in the same order; a step with an event is handed back to
:func:`_steps`, which takes it again from its start). No array is passed to a
non-inlined function in the time loop except at events. Every jitted function that
passes arrays on to another one (or uses one last inside a branch) pays an atomic
increment and decrement of each array's reference count per call; the helpers
called in loops (the event function on the interpolant, the deck at a point) are
therefore leaves: loops over the modes with the branches inside, calling nothing
that takes arrays.

Control force (paper eq. 5): ``CTRL_PAPER`` evaluates ``F = (E0 - E) / du`` at
each grid point with ``du = u' dt`` the horizontal travel over the coming step
and holds it over the step (a zero-order hold); ``CTRL_CONTINUOUS`` uses its
``dt -> 0`` limit ``F = (sum c L'^2 - sum F_a e_z w'_f) / u'`` inside every stage.
"""
import math

import numpy as np
from numba import njit, types
from numba.core import cgutils
from numba.extending import intrinsic
from numba.np.arrayobj import make_array

from hsi_crowd.constants import G  # noqa: E402  [m/s^2] (absolute: kernel copies load from files)

# ----------------------------------------------------------------------------------
# Section 1: layout
# ----------------------------------------------------------------------------------
# ---- the interface arrays (allocated by hsi_crowd.kernel.engine) -------------------------
# rows of PD (float per pedestrian): parameters
P_MASS, P_K, P_L0, P_C, P_COS, P_SIN, P_E0, P_T_ARRIVE, P_X0, P_Z0, P_UD0 = range(11)
# state
S_U, S_Z, S_UD, S_ZD = 11, 12, 13, 14
# feet: x of slot 0/1, contact flag of slot 0/1
F_X0, F_X1, F_ON0, F_ON1 = 15, 16, 17, 18
# walker values kept between events
W_LTD = 19  # trailing-leg length at the touch-down that opened double support [m]
W_FC = 20  # control force held over the current step [N]
# accumulators
A_NTD, A_NTD_DECK, A_T_FIRST, A_X_FIRST, A_T_LAST, A_X_LAST = 21, 22, 23, 24, 25, 26
A_W_CTRL, A_FMAX, A_FSUM, A_TDECK, A_GRF_MAX, A_T_END, A_X_END = 27, 28, 29, 30, 31, 32, 33
A_T_START, A_W_CTRL_DECK = 34, 35
NPD = 36

# rows of PI (int per pedestrian)
I_PHASE, I_LEAD, I_REASON = 0, 1, 2
NPI = 3
# foot slots (the first index of PHI, the leg of F_X0/F_X1)
LEG_0, LEG_1 = 0, 1
# rows of X (final state of every walker)
X_U, X_Z, X_UD, X_ZD = range(4)
NX = 4

# gait phases
PH_WAIT, PH_SINGLE, PH_DOUBLE, PH_DONE, PH_STUMBLED = 0, 1, 2, 3, 4
# stumble reasons
R_NONE, R_LOW, R_STOPPED, R_TAKEOFF, R_FLIGHT, R_CLEARANCE, R_TIMEOUT = 0, 1, 2, 3, 4, 5, 6

# integrators and control laws
INT_RK4, INT_NEWMARK = 0, 1
CTRL_NONE, CTRL_PAPER, CTRL_CONTINUOUS = 0, 1, 2
SHAPE_SINE, SHAPE_TABLE = 0, 1

# event kinds in the event log
EV_TD, EV_TO, EV_STUMBLE, EV_DONE, EV_VLO, EV_START = 0, 1, 2, 3, 4, 5
# columns of the event log (EVLOG)
E_T, E_PED, E_KIND, E_X, E_SLOT = range(5)
NEV = 5

# counters
C_NEV, C_EV_LOST, C_NEWTON_FAIL, C_ROOT_FAIL, C_STEPS, C_PEDSTEPS, C_NREC, C_RING, C_NRING = range(9)
C_EVENTS_LOCATED, C_STOP = 9, 10
NC = 11

# station statistics rows
ST_MAXW, ST_MAXA, ST_SUMW2, ST_SUMA2, ST_MAXRMS, ST_RINGSUM, ST_N = range(7)
NST = 7

# per-pedestrian record columns (time series of one chosen walker)
RP_U, RP_Z, RP_UD, RP_ZD, RP_UDD, RP_ZDD, RP_GRF0, RP_GRF1, RP_FC, RP_E, RP_PHASE, RP_LEAD = range(12)
RP_X0, RP_X1 = 12, 13
NRP = 14

# result row of find_gait / refine_gait (one per walker)
(GR_Z0, GR_SLOPE, GR_STEP_TIME, GR_STEP_LENGTH, GR_APEX_SPEED, GR_ZD_RESIDUAL, GR_N_FIXED, GR_N_STABLE,
 GR_STATUS, GR_T_TD, GR_T_TO) = range(11)
NGR = 11
# find_gait status
GAIT_OK, GAIT_NONE, GAIT_UNSTABLE = 0, 1, 2
# output row of apex_map
AM_Z, AM_ZD, AM_UD, AM_STEP_TIME, AM_STEP_LENGTH, AM_T_TD, AM_T_TO, AM_STATUS, AM_UD0 = range(9)
NAM = 9
# columns of footfall()'s summary row
FF_TD, FF_TC, FF_T, FF_STEP, FF_XTD, FF_STATUS = range(6)
FF_DLF0, FF_DLF1, FF_DLF2, FF_DLF3, FF_PH1, FF_PH2, FF_PH3 = range(6, 13)
NFF = 13
# tasks of the rigid-ground entry rigid_ground() (one compiled copy of run for all of them)
RG_APEX_MAP, RG_FIND_GAIT, RG_REFINE_GAIT, RG_FOOTFALL = range(4)
# integer options of run() passed through an array (apex_map, footfall: one compiled copy of run)
OPT_KIND, OPT_REC_EVERY, OPT_REC_PED, OPT_REPAIR, OPT_GAIT_MODE = range(5)

# ---- the work arrays of run() and _steps() ------------------------------------------
# rows of WS, the walkers on the deck as a structure of arrays (one column per slot)
(WS_U, WS_Z, WS_UD, WS_ZD,  # state at the start of the interval
 WS_K1U, WS_K1Z,  # first stage: accelerations at the start of the interval
 WS_SU, WS_SZ, WS_SUD, WS_SZD,  # state at the stage being evaluated
 WS_U1, WS_Z1, WS_UD1, WS_ZD1,  # end state (RK4: accumulated over the stages)
 WS_DUDD, WS_DZDD,  # accelerations of the evaluation just made
 WS_PLZ, WS_PTZ,  # vertical force of the leading / trailing leg on the walker, same evaluation
 WS_LL, WS_LT,  # leading / trailing leg length
 WS_ESPR,  # spring energy of the legs
 WS_FCE,  # continuous control force at the evaluation
 WS_WL, WS_WDL, WS_WT, WS_WDT,  # deck displacement and velocity under the leading / trailing foot
 WS_M, WS_IM, WS_K, WS_L0, WS_C, WS_SIN, WS_COS, WS_E0,  # parameters (IM = 1/m)
 WS_XL, WS_XT,  # leading / trailing foot position
 WS_DS,  # 1 in double support, 0 in single
 WS_LTD, WS_IDEN,  # trailing-leg length at touch-down, 1 / (l0 - that) (the damper, eq. 2)
 WS_FC,  # control force held over the step (paper's law)
 WS_TDECK, WS_FSUM, WS_FMAX, WS_GRFMAX, WS_WCTRL, WS_WCTRL_DECK,  # accumulators (as A_*)
 WS_UGRID,  # u at the last grid point (control work)
 WS_NMA_U, WS_NMA_Z,  # Newmark: accelerations at the end, iterated
 WS_NMI00, WS_NMI01, WS_NMI10, WS_NMI11,  # Newmark: inverse of the frozen 2x2 iteration matrix
 WS_REMOVE,  # removal mark (0 stays, 1 + reason stumbled, -1 left the deck)
 WS_FLAG,  # scratch: 1 where a walker's screen (events, end-of-step checks) needs the full test
 ) = range(55)
NWS = 55
#: rows a slot keeps when another walker's swap-removal moves it (the rest is recomputed
#: at the next evaluation)
WS_CARRIED = (WS_U, WS_Z, WS_UD, WS_ZD, WS_K1U, WS_K1Z, WS_LL, WS_M, WS_IM, WS_K, WS_L0, WS_C, WS_SIN, WS_COS,
              WS_E0, WS_XL, WS_XT, WS_DS, WS_LTD, WS_IDEN, WS_FC, WS_TDECK, WS_FSUM, WS_FMAX, WS_GRFMAX,
              WS_WCTRL, WS_WCTRL_DECK, WS_UGRID)
# rows of DK, the deck's work array (one column per mode)
(DK_A0,  # deck accelerations at the start of the interval (first stage)
 DK_SY, DK_SV,  # deck displacements / velocities at the stage being evaluated
 DK_Y1, DK_V1,  # end state (RK4: accumulated over the stages)
 DK_DA,  # deck accelerations of the evaluation just made
 DK_Q,  # modal loads of the evaluation
 DK_YE, DK_VE, DK_AE,  # end of a whole interval, kept while a substep goes to an event
 DK_NMA, DK_NMS,  # Newmark: accelerations at the end, iterated; 1 + h xi om + h^2 om^2 / 4
 DK_SPARE,  # unused (was the event search's scratch; kept so that the rows below keep their numbers)
 DK_SCRATCH,  # scratch: mode shapes at a point
 DK_PHIHI,  # largest value of each mode's shape over the deck (bounds of the event screen)
 ) = range(15)
DK_STAGE_A = 15  # 5 rows: deck accelerations of the evaluations of the current interval, by stage
DK_HERMITE = 20  # 6 rows: quintic Hermite coefficients of the deck's step (in the step fraction)
DK_S1Y, DK_S1V, DK_S2Y, DK_S2V, DK_S3Y, DK_S3V, DK_S4Y, DK_S4V = 26, 27, 28, 29, 30, 31, 32, 33  # deck at stages
DK_TA = 34  # deck acceleration at the start of a walker's substep
DK_ZPY, DK_ZPV, DK_ZTY, DK_ZTV = 35, 36, 37, 38  # deck response to one walker: as stepped / as repaired
DK_CY, DK_CV, DK_CA = 39, 40, 41  # corrections of the deck's end state summed over repaired walkers
DK_QE = 42  # the repaired walker's modal load in the end evaluation of the step
DK_O2Y, DK_O2V, DK_O4Y, DK_O4V = 43, 44, 45, 46  # the rest of the deck at a substep's middle and end
DK_ZEY, DK_ZEV, DK_ZAY, DK_ZAV, DK_ZSY, DK_ZSV = 47, 48, 49, 50, 51, 52  # walker's response: end, sums, stage
DK_EA = 53  # deck acceleration under the walker at the end of the step
DK_PHILO = 54  # smallest value of each mode's shape over the deck (taken apart from _rows, as WS_FLAG)
NDK = 55
assert NDK == 55 and NWS == 55  # _rows() spells out 54 rows (WS_FLAG and DK_PHILO, the 55th, are taken apart)
# entries of wk, one walker's data for the event search on the interpolant of an interval
(WK_U0, WK_UD0, WK_UDD0, WK_U1, WK_UD1, WK_UDD1,  # u, u', u'' at both ends
 WK_Z0, WK_ZD0, WK_ZDD0, WK_Z1, WK_ZD1, WK_ZDD1,  # z, z', z'' at both ends
 WK_L0, WK_SIN, WK_COS, WK_XF,  # leg length, sin / cos theta0, the foot of a toe-off or mid-stance
 ) = range(16)
NWK = 16
# evaluations of the whole system in an interval (the stage counter of _steps): the first
# stage at its start, RK4's stages 2-4 (Newmark's iterations use STAGE_2), the end
STAGE_START, STAGE_2, STAGE_3, STAGE_4, STAGE_END = range(5)
# entries of IS, _steps' state between calls
IS_STEP, IS_NEED_EVAL, IS_NEXT, IS_N_REMOVE = range(4)
NIS = 4
# rows of PF, a walker's leg loads at the four RK4 stages (columns)
PF_LEAD, PF_TRAIL = 0, 1

# ----------------------------------------------------------------------------------
# Section 2: numba-accelerated functions
# ----------------------------------------------------------------------------------
# Hot code is compiled with the NumPy error model (no zero-division checks: they stop
# the vectoriser). Helpers called in the time loop take scalars only (LLVM inlines them;
# passing arrays to a non-inlined jitted function costs reference counting per array and
# call).
#
# Fast-math, and where it may be used. A kernel loaded from Numba's cache must compute
# bitwise what the same kernel compiled in the process computes (serial = Dask, reruns of
# a realization). With FMA contraction or reassociation that fails for code the gait
# search executes: rigid_ground -> apex_map -> run -> _steps is compiled into
# rigid_ground's own library, and the copy a freshly compiling process executes is not
# optimised like the copy written to the cache, so that gaits differed by 4e-10 m between the two
# (measured: kernels with contraction in the walker's leaf functions). The gait search
# runs one walker on rigid ground, so code it executes is compiled without fast-math
# (_FM_WALKER: _steps, _legs, _f_continuous, the event search); code it never executes keeps
# FMA contraction (_FM_CROWD): the deck's modes (it has none), the crowd's vectorised stage
# evaluation (n >= _NVEC, through _legs_crowd, the same physics as _legs) and the
# walker-by-walker event repair (n >= REPAIR_FROM); the modal-load reduction over a crowd
# also reassociates (_FM_SUM). Runs of crowds start only from Python, and those agree
# between compiled and cached kernels with fast-math too (measured). Two flavours of the
# whole of _steps (strict for one walker, fast-math for crowds) gave no measurable speed
# and 2.6x the compile time. tests/orchestration/test_study_real.py checks cached = compiled, gait
# tables included.
_FM_WALKER = set()
_FM_CROWD = {"contract"}
_FM_SUM = {"contract", "reassoc"}


@intrinsic
def _unowned(typingctx, arr):
    """The same array without an owner (its meminfo NULL): no reference counting on it or
    on the views taken from it.

    Every view of an array (a row ``WS[WS_U]``, an array passed into an inlined block)
    holds a reference, counted by atomic increments and decrements that LLVM cannot
    remove where a view's lifetime ends in several branches: in the time loop that cost
    more than the arithmetic (measured: 4-6x the whole step). The work arrays of a grid
    step are therefore used through unowned copies of themselves, taken once on entry of
    :func:`_steps` and :func:`_repair`, whose owners (the caller's arrays) outlive them;
    an unowned array must never be returned or stored.
    """
    if not isinstance(arr, types.Array):
        return None

    def codegen(context, builder, signature, args):
        src = make_array(arr)(context, builder, value=args[0])
        dst = make_array(arr)(context, builder)
        for name in ("nitems", "itemsize", "data", "shape", "strides"):
            setattr(dst, name, getattr(src, name))
        dst.meminfo = cgutils.get_null_value(dst.meminfo.type)
        dst.parent = cgutils.get_null_value(dst.parent.type)
        return dst._getvalue()

    return arr(arr), codegen


@njit(cache=True, nogil=True, inline="always")
def _shape_point(x, nm, kind, ng, span):
    """Where the mode shapes at x come from, for a loop over the modes (the one definition of
    the deck's shapes at a point in the kernel): (modes to take, 0 off the deck; sines?;
    sin(a) and 2 cos(a) at a = pi x / span for the sines' Chebyshev recurrence
    (:func:`_sine_next`); the node of the table (ng nodes over the span) at or below x and
    the fraction to the next, for :func:`_lerp`)."""
    n = nm if (x >= 0.0 and x <= span) else 0
    sine = kind == SHAPE_SINE
    s1 = 0.0
    c2 = 0.0
    i0 = 0
    fr = 0.0
    if n > 0:
        if sine:
            a = math.pi * x / span
            s1 = math.sin(a)
            c2 = 2.0 * math.cos(a)
        else:
            pos = x / span * (ng - 1)
            i0 = min(int(pos), ng - 2)
            fr = pos - i0
    return n, sine, s1, c2, i0, fr


@njit(cache=True, nogil=True, inline="always")
def _sine_next(c2, s_prev, s_cur):
    """sin((i + 1) a) from sin(i a), sin((i - 1) a) and c2 = 2 cos(a) (Chebyshev)."""
    return c2 * s_cur - s_prev


@njit(cache=True, nogil=True, inline="always")
def _lerp(lo, hi, fr):
    """The value a fraction fr of the way from lo to hi (a tabulated shape between nodes)."""
    return lo * (1.0 - fr) + hi * fr


@njit(cache=True, nogil=True, inline="always")
def _shape_next(i, sine, s1, c2, sm, sc, lo, hi, fr):
    """Mode i's shape at the point of :func:`_shape_point`, for a loop over the modes in
    order: (phi, sm, sc), the sines' recurrence state (sin((i - 1) a), sin(i a)) carried
    from mode to mode; lo, hi: a table's values at the point's two nodes (unused for sines)."""
    if not sine:
        return _lerp(lo, hi, fr), sm, sc
    if i == 0:
        return s1, sm, sc
    phi = _sine_next(c2, sm, sc)
    return phi, sc, phi


@njit(cache=True, nogil=True)
def _w_at(x, Y, nm, kind, tab, span):
    """Deck deflection at x from modal coordinates Y (0 off the deck)."""
    # (one loop over the modes with the shape's branch inside it: Numba's
    # reference-count pruning then drops the increments of the array arguments; with a
    # branch holding their last use it keeps them, two atomic operations per array per
    # call. Reference counting was a sixth of a crowd's run time before the event
    # helpers were made leaves of this form.)
    n, sine, s1, c2, i0, fr = _shape_point(x, nm, kind, tab.shape[1], span)
    w = 0.0
    sm = 0.0
    sc = s1
    for i in range(n):
        lo, hi = (0.0, 0.0) if sine else (tab[i, i0], tab[i, i0 + 1])
        phi, sm, sc = _shape_next(i, sine, s1, c2, sm, sc, lo, hi, fr)
        w += phi * Y[i]
    return w


@njit(cache=True, nogil=True)
def shapes_at(x, nm, kind, tab, span, out):
    """Mode shapes at x into out[:nm] (Chebyshev recurrence for sines; 0 off the deck):
    the values :func:`_w_at` weighs."""
    n, sine, s1, c2, i0, fr = _shape_point(x, nm, kind, tab.shape[1], span)
    for i in range(n, nm):
        out[i] = 0.0
    sm = 0.0
    sc = s1
    for i in range(n):
        lo, hi = (0.0, 0.0) if sine else (tab[i, i0], tab[i, i0 + 1])
        out[i], sm, sc = _shape_next(i, sine, s1, c2, sm, sc, lo, hi, fr)


# ---- scalar helpers of the time loop ---------------------------------------------

@njit(cache=True, nogil=True, inline="always")
def _legs_body(u, z, ud, zd, xl, wl, wdl, xt, wt, wdt, k, l0, c, ds, ltd, iden):
    """Both legs of one walker, branch-free: ds = 1 in double support, 0 in single.

    The leading leg (foot xl, deck wl, wdl there) is always in contact; the trailing
    leg (foot xt) only when ds = 1. The damper is shared by the paper's law with
    alpha = clamp((L_t - L_t(TD)) iden), iden = 1 / (l0 - L_t(TD)); in single
    support alpha = 1 (the stance leg has the full c). Returns
    (Fx, Fz, P_lead, P_trail, L_lead, L_trail, P_diss, P_deck, spring energy), with
    P_* the vertical force of each leg on the walker (the deck gets -P_* phi).
    """
    rx = u - xl
    rz = z - wl
    L = math.sqrt(rx * rx + rz * rz)
    iL = 1.0 / L
    ex = rx * iL
    ez = rz * iL
    Ld = ex * ud + ez * (zd - wdl)
    rxt = u - xt
    rzt = z - wt
    Lt = math.sqrt(rxt * rxt + rzt * rzt)
    iLt = 1.0 / max(Lt, 1e-300)
    ext = rxt * iLt
    ezt = rzt * iLt
    Ldt = ext * ud + ezt * (zd - wdt)
    al = (Lt - ltd) * iden
    al = min(max(al, 0.0), 1.0)
    al = ds * al + (1.0 - ds)
    cl = al * c
    ct = (1.0 - al) * c
    dl = l0 - L
    dtr = l0 - Lt
    Fl = k * dl - cl * Ld
    Ft = ds * (k * dtr - ct * Ldt)
    plz = Fl * ez
    ptz = Ft * ezt
    fx = Fl * ex + Ft * ext
    fz = plz + ptz
    pdiss = cl * Ld * Ld + ct * Ldt * Ldt
    pdeck = plz * wdl + ptz * wdt
    espr = 0.5 * k * (dl * dl + ds * (dtr * dtr))
    return fx, fz, plz, ptz, L, Lt, pdiss, pdeck, espr


@njit(cache=True, nogil=True, error_model="numpy", fastmath=_FM_WALKER)
def _legs(u, z, ud, zd, xl, wl, wdl, xt, wt, wdt, k, l0, c, ds, ltd, iden):
    """:func:`_legs_body` without fast-math (the walker path; see _FM_WALKER)."""
    return _legs_body(u, z, ud, zd, xl, wl, wdl, xt, wt, wdt, k, l0, c, ds, ltd, iden)


@njit(cache=True, nogil=True, error_model="numpy", fastmath=_FM_CROWD)
def _legs_crowd(u, z, ud, zd, xl, wl, wdl, xt, wt, wdt, k, l0, c, ds, ltd, iden):
    """:func:`_legs_body` with FMA contraction, for code only crowds execute (_FM_CROWD)."""
    return _legs_body(u, z, ud, zd, xl, wl, wdl, xt, wt, wdt, k, l0, c, ds, ltd, iden)


@njit(cache=True, nogil=True, inline="always")
def _stance_leg_body(u, z, ud, zd, xl, wl, wdl, k, l0, c):
    """The stance leg of a walker in single support: :func:`_legs_body` with ds = 0,
    written for that case (there the trailing leg's terms are exact zeros and the damper
    share alpha is exactly 1), for the crowd's single-support slots. Returns
    (Fx, P_lead, L_lead, P_diss, P_deck, spring energy); Fz = P_lead."""
    rx = u - xl
    rz = z - wl
    L = math.sqrt(rx * rx + rz * rz)
    iL = 1.0 / L
    ex = rx * iL
    ez = rz * iL
    Ld = ex * ud + ez * (zd - wdl)
    dl = l0 - L
    Fl = k * dl - c * Ld
    plz = Fl * ez
    return Fl * ex, plz, L, c * Ld * Ld, plz * wdl, 0.5 * k * (dl * dl)


@njit(cache=True, nogil=True, error_model="numpy", fastmath=_FM_WALKER)
def _stance_leg(u, z, ud, zd, xl, wl, wdl, k, l0, c):
    """:func:`_stance_leg_body` without fast-math (one walker's own steps, _walker_rk4)."""
    return _stance_leg_body(u, z, ud, zd, xl, wl, wdl, k, l0, c)


@njit(cache=True, nogil=True, error_model="numpy", fastmath=_FM_CROWD)
def _stance_leg_crowd(u, z, ud, zd, xl, wl, wdl, k, l0, c):
    """:func:`_stance_leg_body` with FMA contraction (crowds only, as _legs_crowd)."""
    return _stance_leg_body(u, z, ud, zd, xl, wl, wdl, k, l0, c)


@njit(cache=True, nogil=True, error_model="numpy", fastmath=_FM_WALKER)
def _f_continuous(pdiss, pdeck, ud):
    """Continuous-time control force (the dt -> 0 limit of paper eq. 5): the power the
    dampers dissipate minus the power the legs put into the deck, over u' [N]; 0 when the
    walker barely moves forward."""
    return (pdiss - pdeck) / ud if ud > 1e-9 else 0.0


@njit(cache=True, nogil=True, error_model="numpy")
def _g_of(ev, u, z, l0, sn, xf, w_tip, w_foot):
    """Event function of one walker (events: g crosses from > 0 to <= 0), from the
    deck's deflection at the swing-leg tip (w_tip) or under the trailing foot (w_foot).

    EV_TD: swing-leg tip height over the deck, z - l0 sin(theta0) - w_tip;
    EV_TO: l0 - trailing-leg length (trailing foot xf); EV_VLO: stance foot xf - u
    (gait mode).
    """
    if ev == EV_TD:
        return _tip_gap(z, l0, sn, w_tip)
    if ev == EV_VLO:
        return xf - u
    return l0 - _leg_length(u, z, xf, w_foot)


@njit(cache=True, nogil=True, error_model="numpy")
def _g_state(ev, u, z, l0, sn, cs, xf, Y, nm, kind, tab, span, PT, a):
    """Event function of one walker at a state, the deck's modal displacements Y (the
    trailing foot's cached shapes in PT)."""
    # (a function that passes arrays on pays one pair of atomic reference-count
    # operations per array per call, a leaf like _w_at none: hot loops call leaves)
    return _g_of(ev, u, z, l0, sn, xf, _w_at(_tip_x(u, l0, cs), Y, nm if ev == EV_TD else 0, kind, tab, span),
                 _modal_sum(PT, a, Y, nm if ev == EV_TO else 0))


# [m] |g| on the interpolant at which its root is taken: a few rounding units of the
# event function (metres of order 1), 100x below the substep's residual bar _EV_TOL.
# (A tighter bar is never met: the iteration then only halves a bracket of rounding
# noise, which doubled the evaluations per event.)
_ROOT_TOL = 1e-13


@njit(cache=True, nogil=True, error_model="numpy")
def _qh_d(th, h, p0, v0, a0, p1, v1, a1):
    """Quintic Hermite interpolation on [0, 1] of a value with its first two derivatives
    (in time, step h) known at both ends, and the interpolant's derivative in th."""
    t2 = th * th
    t3 = t2 * th
    t4 = t3 * th
    t5 = t4 * th
    h0 = 1.0 - 10.0 * t3 + 15.0 * t4 - 6.0 * t5
    h1 = th - 6.0 * t3 + 8.0 * t4 - 3.0 * t5
    h2 = 0.5 * t2 - 1.5 * t3 + 1.5 * t4 - 0.5 * t5
    h3 = 10.0 * t3 - 15.0 * t4 + 6.0 * t5
    h4 = -4.0 * t3 + 7.0 * t4 - 3.0 * t5
    h5 = 0.5 * t3 - t4 + 0.5 * t5
    hh = h * h
    p = h0 * p0 + h1 * h * v0 + h2 * hh * a0 + h3 * p1 + h4 * h * v1 + h5 * hh * a1
    d3 = 30.0 * t2 - 60.0 * t3 + 30.0 * t4  # dh3/dth = -dh0/dth
    d1 = 1.0 - 18.0 * t2 + 32.0 * t3 - 15.0 * t4
    d2 = th - 4.5 * t2 + 6.0 * t3 - 2.5 * t4
    d4 = -12.0 * t2 + 28.0 * t3 - 15.0 * t4
    d5 = 1.5 * t2 - 4.0 * t3 + 2.5 * t4
    return p, d3 * (p1 - p0) + d1 * h * v0 + d2 * hh * a0 + d4 * h * v1 + d5 * hh * a1


@njit(cache=True, nogil=True, inline="always")
def _g_interp(ev, th, h, wk, Y0, V0, A0, Y1, V1, A1, nm, kind, tab, span, PT, a):
    """The event function of one walker on the step's quintic Hermite interpolant at the
    fraction th of the step (the walker's u, z from wk, the modes from the six arrays), and
    its exact derivative dg/dth there.

    The value is bitwise :func:`_g_of` of the interpolated state: the same leaves
    (:func:`_tip_gap`, :func:`_leg_length`, the shapes of :func:`_shape_point`) and the
    sums of :func:`_w_at` and :func:`_modal_sum`; the modes' values are made and used
    in one loop, not stored. On the deck the shapes' slopes are those of the sines (the
    Chebyshev recurrence of the cosines beside that of the sines) or of the table's linear
    pieces; off the deck w = 0."""
    u, ut = _qh_d(th, h, wk[WK_U0], wk[WK_UD0], wk[WK_UDD0], wk[WK_U1], wk[WK_UD1], wk[WK_UDD1])
    if ev == EV_VLO:
        return wk[WK_XF] - u, -ut
    z, zt = _qh_d(th, h, wk[WK_Z0], wk[WK_ZD0], wk[WK_ZDD0], wk[WK_Z1], wk[WK_ZD1], wk[WK_ZDD1])
    l0 = wk[WK_L0]
    if ev == EV_TO:
        wf = 0.0
        wft = 0.0
        for i in range(nm):
            y, yt = _qh_d(th, h, Y0[i], V0[i], A0[i], Y1[i], V1[i], A1[i])
            wf += PT[i, a] * y
            wft += PT[i, a] * yt
        xf = wk[WK_XF]
        L = _leg_length(u, z, xf, wf)
        # dL/dth = (rx u_t + rz (z_t - wf_t)) / L
        return l0 - L, -((u - xf) * ut + (z - wf) * (zt - wft)) / L
    # EV_TD: the swing-leg tip over the deck
    ng = tab.shape[1]
    n, sine, s1, c2, i0, fr = _shape_point(_tip_x(u, l0, wk[WK_COS]), nm, kind, ng, span)
    kx = math.pi / span if sine else (ng - 1) / span  # d(argument)/dx: sines, or nodes per metre
    w = 0.0
    wt = 0.0
    sm = 0.0
    sc = s1
    cm = 1.0  # cos(0 ang), cos(1 ang): the cosines' recurrence
    cc = 0.5 * c2
    for i in range(n):
        y, yt = _qh_d(th, h, Y0[i], V0[i], A0[i], Y1[i], V1[i], A1[i])
        lo, hi = (0.0, 0.0) if sine else (tab[i, i0], tab[i, i0 + 1])
        phi, sm, sc = _shape_next(i, sine, s1, c2, sm, sc, lo, hi, fr)
        if not sine:
            dphi = (hi - lo) * kx
        elif i == 0:
            dphi = kx * cc
        else:
            cn = _sine_next(c2, cm, cc)  # (the cosines' recurrence is the same)
            cm = cc
            cc = cn
            dphi = (i + 1) * kx * cc
        w += phi * y
        wt += dphi * ut * y + phi * yt
    return _tip_gap(z, l0, wk[WK_SIN], w), zt - wt


@njit(cache=True, nogil=True, error_model="numpy")
def _locate(ev, h, wk, Y0, V0, A0, Y1, V1, A1, nm, kind, tab, span, PT, a, g_start, g_end):
    """Event instant (fraction of the step) on the interpolant, by Newton's method on the
    interpolant's exact slope (:func:`_g_interp`), from the secant of the step's ends and
    kept inside the bracket of the sign change (a bisection where a Newton step leaves it).

    g_start > 0 and g_end <= 0 are the event function's values at the ends when the screen
    has computed them (else 0 and 1): they are not evaluated again. Returns (theta, slope
    dg/dtheta there); theta = -1 if the interpolant shows no crossing from > 0 to <= 0 over
    the step. (Newton from the secant: over a step the event function is nearly linear, so
    the secant's error is already small and each Newton step squares it. On model event
    functions of a step, benchmarks/bench_locate.py counts about 3 evaluations with their
    slopes per location, where the Illinois regula falsi used before took about 4 and two
    more for a finite-difference slope.)
    """
    # (one evaluation site; stage 0: g(0), 1: g(1), 2: the iteration)
    ta = 0.0
    tb = 1.0
    ga = 0.0
    gb = 0.0
    th = 0.0
    stage = 0
    it = 0  # Newton steps (at most 100)
    if g_start > 0.0:
        # the event function at the ends, known to the screen (bitwise what the
        # interpolant gives there: the quintic Hermite basis is exactly 1 and 0 at the ends)
        ga = g_start
        th = 1.0
        stage = 1
        if g_end <= 0.0:
            gb = g_end
            stage = 2
            th = _false_position(ta, tb, ga, gb)
    while True:
        g, gp = _g_interp(ev, th, h, wk, Y0, V0, A0, Y1, V1, A1, nm, kind, tab, span, PT, a)
        if stage == 0:
            ga = g
            th = 1.0
            stage = 1
            continue
        if stage == 1:
            gb = g
            if not (ga > 0.0 and gb <= 0.0):
                return -1.0, 0.0
            stage = 2
            th = _false_position(ta, tb, ga, gb)
            continue
        if abs(g) < _ROOT_TOL or (tb - ta) < 1e-15 or it == 100:
            return th, gp
        if g > 0.0:
            ta = th
            ga = g
        else:
            tb = th
            gb = g
        it += 1
        tn = th - g / gp
        if not (tn > ta and tn < tb):
            tn = 0.5 * (ta + tb)
        th = tn


@njit(cache=True, nogil=True, inline="always")
def _false_position(ta, tb, ga, gb):
    """The secant (regula falsi) point on [ta, tb] (g(ta) = ga > 0,
    g(tb) = gb <= 0), the bisection where the secant leaves the open interval."""
    tc = tb - gb * (tb - ta) / (gb - ga)
    if not (tc > ta and tc < tb):
        tc = 0.5 * (ta + tb)
    return tc


@njit(cache=True, nogil=True)
def _log_event(EVLOG, C, t, j, kind, x, slot):
    n = C[C_NEV]
    if n < EVLOG.shape[0]:
        EVLOG[n, E_T] = t
        EVLOG[n, E_PED] = j
        EVLOG[n, E_KIND] = kind
        EVLOG[n, E_X] = x
        EVLOG[n, E_SLOT] = slot
        C[C_NEV] = n + 1
    else:
        C[C_EV_LOST] += 1


@njit(cache=True, nogil=True, inline="always")
def _station_sample(ST, ring, ir, s, nwin, phi_st, Y, A, nm):
    """One grid sample of station s: w and a from the modal displacements Y and
    accelerations A, their peaks and sums of squares, the sample count, and a^2 into
    slot ir of the running-RMS ring (nwin > 0). Returns (w, a). The deck-alone kernel
    (:func:`hsi_crowd.kernel._deck_kernel.modal_statistics`) restates this update in
    block form for the paired models, bitwise the same numbers (its FMA choices copied;
    tests/validation/cross_implementation/test_paired.py restates this function and
    checks both): change one, change the other."""
    w = 0.0
    acc = 0.0
    for i in range(nm):
        w += phi_st[s, i] * Y[i]
        acc += phi_st[s, i] * A[i]
    if abs(w) > ST[ST_MAXW, s]:
        ST[ST_MAXW, s] = abs(w)
    if abs(acc) > ST[ST_MAXA, s]:
        ST[ST_MAXA, s] = abs(acc)
    ST[ST_SUMW2, s] += w * w
    ST[ST_SUMA2, s] += acc * acc
    ST[ST_N, s] += 1.0
    if nwin > 0:
        ST[ST_RINGSUM, s] += acc * acc - ring[ir, s]
        ring[ir, s] = acc * acc
    return w, acc


@njit(cache=True, nogil=True, inline="always")
def _station_window(ST, ring, ir, nring, nwin, nst, top):
    """After a sample of every station, with the ring advanced to slot ir and nring
    samples taken: the exact re-summation once per window (ir back at 0: keeps the
    running sum free of drift) and, from the first full window on, the largest running
    RMS. top[s]: the largest ring sum of station s whose RMS was taken (zeros at the
    start)."""
    if ir == 0:
        for s in range(nst):
            tot = 0.0
            for q in range(nwin):
                tot += ring[q, s]
            ST[ST_RINGSUM, s] = tot
    if nring >= nwin:
        for s in range(nst):
            # (sqrt(max(x, 0) / nwin) is non-decreasing in x and the maximum never decreases: a
            # ring sum not above one already taken cannot give a new maximum, so the division
            # and the square root are skipped for it; the same maxima as taking every one)
            x = ST[ST_RINGSUM, s]
            if x > top[s]:
                top[s] = x
                r = math.sqrt(max(x, 0.0) / nwin)
                if r > ST[ST_MAXRMS, s]:
                    ST[ST_MAXRMS, s] = r


@njit(cache=True, nogil=True, error_model="numpy")
def _modal_sum(F, a, Y, nm):
    """sum_i F[i, a] Y[i] (cached shapes of one foot times modal values)."""
    w = 0.0
    for i in range(nm):
        w += F[i, a] * Y[i]
    return w


_SPLIT_SLACK = 4  # single-support slots kept below the split for walkers touching down
# [slots] the row length of WS, PL and PT for crowds of up to _S walkers: the stage
# evaluation then indexes their rows through flat views at this compile-time stride
# (see _evaluate_flat); 520 (4160 bytes) so that rows do not fall on the same cache sets
_S = 520
_NVEC = 4  # walkers on the deck from which the stage evaluation takes the vectorised path
_EV_TOL = 1e-11  # [m] event residual above which the substep is polished by Newton steps
_J_FULL, _J_SUB = 1, 2  # jobs of the interval loop: whole remaining step / substep to an event
_EV_SLIP = 1e-8  # [m] an event function this far below zero at an interval start is an event there


# ---- per-walker event repair (RK4) -----------------------------------------------
# The step is taken for the whole system with every walker's contact as at its
# start; a walker whose event function changed sign is then re-integrated alone
# through its events, against the deck's motion over the step (the quintic Hermite
# interpolant of the deck's two end states), and the deck's end state is corrected
# by the difference of that walker's two load histories, integrated by RK4 on the
# (linear, uncoupled) modal equations. See the module docstring for the error.

@njit(cache=True, nogil=True, error_model="numpy", fastmath=_FM_CROWD)
def _deck_coeffs(DK, Y0, V0, A0, Y1, V1, A1, h, nm):
    """Coefficients c0..c5 (rows DK_HERMITE..) of each mode's quintic Hermite interpolant in the
    step fraction."""
    hh = h * h
    for i in range(nm):
        c0 = Y0[i]
        c1 = h * V0[i]
        c2 = 0.5 * hh * A0[i]
        p = Y1[i] - c0 - c1 - c2
        v = h * V1[i] - c1 - 2.0 * c2
        ac = hh * A1[i] - 2.0 * c2
        DK[DK_HERMITE, i] = c0
        DK[DK_HERMITE + 1, i] = c1
        DK[DK_HERMITE + 2, i] = c2
        DK[DK_HERMITE + 3, i] = 10.0 * p - 4.0 * v + 0.5 * ac
        DK[DK_HERMITE + 4, i] = -15.0 * p + 7.0 * v - ac
        DK[DK_HERMITE + 5, i] = 6.0 * p - 3.0 * v + 0.5 * ac


@njit(cache=True, nogil=True, inline="always")
def _deck_at_body(DK, th, h, nm, rY, rV, rA):
    """The deck's interpolant at step fraction th: modal displacements, velocities and
    (rA >= 0) accelerations into rows rY, rV, rA of DK (inlined in _rk4_az; :func:`_deck_at`
    elsewhere)."""
    for i in range(nm):
        c1 = DK[DK_HERMITE + 1, i]
        c2 = DK[DK_HERMITE + 2, i]
        c3 = DK[DK_HERMITE + 3, i]
        c4 = DK[DK_HERMITE + 4, i]
        c5 = DK[DK_HERMITE + 5, i]
        DK[rY, i] = DK[DK_HERMITE, i] + th * (c1 + th * (c2 + th * (c3 + th * (c4 + th * c5))))
        DK[rV, i] = (c1 + th * (2.0 * c2 + th * (3.0 * c3 + th * (4.0 * c4 + th * 5.0 * c5)))) / h
        if rA >= 0:
            DK[rA, i] = (2.0 * c2 + th * (6.0 * c3 + th * (12.0 * c4 + th * 20.0 * c5))) / (h * h)


@njit(cache=True, nogil=True, error_model="numpy", fastmath=_FM_CROWD)
def _deck_at(DK, th, h, nm, rY, rV, rA):
    """:func:`_deck_at_body` as a function of its own (with FMA contraction)."""
    _deck_at_body(DK, th, h, nm, rY, rV, rA)


@njit(cache=True, nogil=True, inline="always")
def _eval1_body(a, u, z, ud, zd, WS, PL, PT, DK, rY, rV, nm, cont):
    """Derivatives and leg outputs of walker (slot) a at a state, the deck's modal
    displacements and velocities in rows rY, rV of DK: (u'', z'', P_lead, P_trail,
    L_lead, L_trail, spring energy, control force). Inlined in the repair's RK4 substeps
    (_rk4_az, _rk4_loads: a call passes four arrays, about forty words); :func:`_eval1`
    elsewhere."""
    wl = 0.0
    wdl = 0.0
    wt = 0.0
    wdt = 0.0
    for i in range(nm):
        p = PL[i, a]
        q = PT[i, a]
        y = DK[rY, i]
        v = DK[rV, i]
        wl += p * y
        wdl += p * v
        wt += q * y
        wdt += q * v
    fx, fz, plz, ptz, L, Lt, pdiss, pdeck, espr = _legs_crowd(
        u, z, ud, zd, WS[WS_XL, a], wl, wdl, WS[WS_XT, a], wt, wdt,
        WS[WS_K, a], WS[WS_L0, a], WS[WS_C, a], WS[WS_DS, a], WS[WS_LTD, a], WS[WS_IDEN, a])
    fcv = _f_continuous(pdiss, pdeck, ud) if cont else WS[WS_FC, a]
    im = WS[WS_IM, a]
    return (fx + fcv) * im, fz * im - G, plz, ptz, L, Lt, espr, fcv


@njit(cache=True, nogil=True, error_model="numpy", fastmath=_FM_CROWD)
def _eval1(a, u, z, ud, zd, WS, PL, PT, DK, rY, rV, nm, cont):
    """:func:`_eval1_body` as a function of its own (with FMA contraction), for the repair."""
    return _eval1_body(a, u, z, ud, zd, WS, PL, PT, DK, rY, rV, nm, cont)


@njit(cache=True, nogil=True, error_model="numpy", fastmath=_FM_CROWD)
def _rk4_loads(a, u, z, ud, zd, ku, kz, hs, WS, PL, PT, DK, nm, cont, PF):
    """The RK4 stages 2-4 of a step of length hs of walker a alone, from (u, z, u', z')
    with first stage (ku, kz), the deck at the second/third and fourth stages read from
    rows _S2*, _S3*, _S4* of DK: their vertical leg loads into columns 1-3 of PF (column
    0 holds the first stage's). (The repair needs the loads only, not the end state.)"""
    c = 0.5 * hs
    u2 = u + c * ud
    z2 = z + c * zd
    ud2 = ud + c * ku
    zd2 = zd + c * kz
    k2u, k2z, pl, pt, L, Lt, espr, fcv = _eval1_body(a, u2, z2, ud2, zd2, WS, PL, PT, DK, DK_S2Y, DK_S2V, nm, cont)
    PF[PF_LEAD, 1] = pl
    PF[PF_TRAIL, 1] = pt
    u3 = u + c * ud2
    z3 = z + c * zd2
    ud3 = ud + c * k2u
    zd3 = zd + c * k2z
    k3u, k3z, pl, pt, L, Lt, espr, fcv = _eval1_body(a, u3, z3, ud3, zd3, WS, PL, PT, DK, DK_S3Y, DK_S3V, nm, cont)
    PF[PF_LEAD, 2] = pl
    PF[PF_TRAIL, 2] = pt
    u4 = u + hs * ud3
    z4 = z + hs * zd3
    ud4 = ud + hs * k3u
    zd4 = zd + hs * k3z
    k4u, k4z, pl, pt, L, Lt, espr, fcv = _eval1_body(a, u4, z4, ud4, zd4, WS, PL, PT, DK, DK_S4Y, DK_S4V, nm, cont)
    PF[PF_LEAD, 3] = pl
    PF[PF_TRAIL, 3] = pt


@njit(cache=True, nogil=True, error_model="numpy", fastmath=_FM_CROWD)
def _modal_acc(q, m, xi, om, y, v):
    """Acceleration of one mode (modal mass m, damping ratio xi, circular frequency om)
    under the modal load q at displacement y and velocity v."""
    return q / m - 2.0 * xi * om * v - om * om * y


@njit(cache=True, nogil=True, error_model="numpy", fastmath=_FM_CROWD)
def _rk4_modal_load(DK, rY, rV, a, PL, PT, PF, hs, om, xi, Mm, nm):
    """One RK4 step of length hs of the modal equations (rows rY, rV of DK) under the
    load of walker a alone, its vertical leg loads at the four stages in PF."""
    c = 0.5 * hs
    for i in range(nm):
        p = PL[i, a]
        q = PT[i, a]
        m = Mm[i]
        y0 = DK[rY, i]
        v0 = DK[rV, i]
        a1 = _modal_acc(-(PF[PF_LEAD, 0] * p + PF[PF_TRAIL, 0] * q), m, xi[i], om[i], y0, v0)
        y2 = y0 + c * v0
        v2 = v0 + c * a1
        a2 = _modal_acc(-(PF[PF_LEAD, 1] * p + PF[PF_TRAIL, 1] * q), m, xi[i], om[i], y2, v2)
        y3 = y0 + c * v2
        v3 = v0 + c * a2
        a3 = _modal_acc(-(PF[PF_LEAD, 2] * p + PF[PF_TRAIL, 2] * q), m, xi[i], om[i], y3, v3)
        y4 = y0 + hs * v3
        v4 = v0 + hs * a3
        a4 = _modal_acc(-(PF[PF_LEAD, 3] * p + PF[PF_TRAIL, 3] * q), m, xi[i], om[i], y4, v4)
        w = hs / 6.0
        DK[rY, i] = y0 + w * (v0 + 2.0 * v2 + 2.0 * v3 + v4)
        DK[rV, i] = v0 + w * (a1 + 2.0 * a2 + 2.0 * a3 + a4)


@njit(cache=True, nogil=True, error_model="numpy")
def _switch(a, ev, tt, u, z, WS, PL, PT, PD, PI, act, EVLOG, C, Yd, nm, kind, tab, span, scratch):
    """Switch the contact of walker (slot) a at its event, at time tt with the COM at
    (u, z) and the deck's modal displacements Yd: touch-down opens double support,
    toe-off closes it, the gait-mode event (mid-stance) stops the run."""
    j = act[a]
    lead = PI[I_LEAD, j]
    if ev == EV_TD:
        new = 1 - lead
        l0 = WS[WS_L0, a]
        # trailing (old stance) leg length at this touch-down, for the damper (eq. 2)
        xs = WS[WS_XL, a]
        ws = _modal_sum(PL, a, Yd, nm)
        ltd = _leg_length(u, z, xs, ws)
        PD[W_LTD, j] = ltd
        WS[WS_LTD, a] = ltd
        den = l0 - ltd
        if den < 1e-12:
            den = 1e-12
        WS[WS_IDEN, a] = 1.0 / den
        xf = _tip_x(u, l0, WS[WS_COS, a])
        PD[F_X0 + new, j] = xf
        PD[F_ON0 + new, j] = 1.0
        shapes_at(xf, nm, kind, tab, span, scratch)
        for i in range(nm):
            PT[i, a] = PL[i, a]
            PL[i, a] = scratch[i]
        WS[WS_XT, a] = xs
        WS[WS_XL, a] = xf
        WS[WS_DS, a] = 1.0
        PI[I_PHASE, j] = PH_DOUBLE
        PI[I_LEAD, j] = new
        PD[A_NTD, j] += 1.0
        if xf >= 0.0 and xf <= span:
            if PD[A_NTD_DECK, j] == 0.0:
                PD[A_T_FIRST, j] = tt
                PD[A_X_FIRST, j] = xf
            PD[A_NTD_DECK, j] += 1.0
            PD[A_T_LAST, j] = tt
            PD[A_X_LAST, j] = xf
        _log_event(EVLOG, C, tt, j, EV_TD, xf, new)
    elif ev == EV_TO:
        tr = 1 - lead
        PD[F_ON0 + tr, j] = 0.0
        for i in range(nm):
            PT[i, a] = 0.0
        WS[WS_DS, a] = 0.0
        WS[WS_IDEN, a] = 0.0
        PI[I_PHASE, j] = PH_SINGLE
        _log_event(EVLOG, C, tt, j, EV_TO, PD[F_X0 + tr, j], tr)
    else:
        _log_event(EVLOG, C, tt, j, EV_VLO, u, lead)
        C[C_STOP] = 1


@njit(cache=True, nogil=True, error_model="numpy")
def _copy_rows(DK, src_y, src_v, dst_y, dst_v, nm):
    for i in range(nm):
        DK[dst_y, i] = DK[src_y, i]
        DK[dst_v, i] = DK[src_v, i]


@njit(cache=True, nogil=True, inline="always")
def _resp_stage(DK, a, PL, PT, pl, pt, first, cn, ro_y, ro_v, rd_y, rd_v, om, xi, Mm, nm):
    """One of the first three RK4 stages of walker a's deck response: its derivative at
    the stage state (rows DK_ZTY, DK_ZTV at the first stage, DK_ZSY, DK_ZSV after), under a's
    leg loads pl, pt there, is added to the weighted sums (rows DK_ZAY, DK_ZAV; weight 1 at
    the first stage, 2 after); the next stage state is _ZT + cn * derivative, and the
    deck a stands on there (rows rd_y, rd_v) the rest of the deck (rows ro_y, ro_v) plus
    that state."""
    for i in range(nm):
        if first:
            ys = DK[DK_ZTY, i]
            vs = DK[DK_ZTV, i]
        else:
            ys = DK[DK_ZSY, i]
            vs = DK[DK_ZSV, i]
        ka = _modal_acc(-(pl * PL[i, a] + pt * PT[i, a]), Mm[i], xi[i], om[i], ys, vs)
        if first:
            DK[DK_ZAY, i] = vs
            DK[DK_ZAV, i] = ka
        else:
            DK[DK_ZAY, i] += 2.0 * vs
            DK[DK_ZAV, i] += 2.0 * ka
        DK[DK_ZSY, i] = DK[DK_ZTY, i] + cn * vs
        DK[DK_ZSV, i] = DK[DK_ZTV, i] + cn * ka
        DK[rd_y, i] = DK[ro_y, i] + DK[DK_ZSY, i]
        DK[rd_v, i] = DK[ro_v, i] + DK[DK_ZSV, i]


@njit(cache=True, nogil=True, error_model="numpy", fastmath=_FM_CROWD)
def _rk4_az(a, u, z, ud, zd, ku, kz, pl, pt, th0, hs, h, WS, PL, PT, DK, nm, cont, om, xi, Mm):
    """One RK4 step of length hs from step fraction th0 of walker a together with the
    deck's response to its load (rows DK_ZTY, DK_ZTV of DK; end in DK_ZEY, DK_ZEV), the rest of
    the deck's motion prescribed by its interpolant (rows DK_HERMITE). (ku, kz, pl, pt): the
    walker's derivatives and leg loads at the start. Returns the walker's end state;
    the deck it stands on at the end is left in rows DK_S4Y, DK_S4V."""
    c = 0.5 * hs
    _deck_at_body(DK, th0 + 0.5 * hs / h, h, nm, DK_O2Y, DK_O2V, -1)
    _deck_at_body(DK, th0 + hs / h, h, nm, DK_O4Y, DK_O4V, -1)
    _resp_stage(DK, a, PL, PT, pl, pt, True, c, DK_O2Y, DK_O2V, DK_S2Y, DK_S2V, om, xi, Mm, nm)
    u2 = u + c * ud
    z2 = z + c * zd
    ud2 = ud + c * ku
    zd2 = zd + c * kz
    k2u, k2z, pl2, pt2, L, Lt, espr, fcv = _eval1_body(a, u2, z2, ud2, zd2, WS, PL, PT, DK, DK_S2Y, DK_S2V, nm, cont)
    _resp_stage(DK, a, PL, PT, pl2, pt2, False, c, DK_O2Y, DK_O2V, DK_S2Y, DK_S2V, om, xi, Mm, nm)
    u3 = u + c * ud2
    z3 = z + c * zd2
    ud3 = ud + c * k2u
    zd3 = zd + c * k2z
    k3u, k3z, pl3, pt3, L, Lt, espr, fcv = _eval1_body(a, u3, z3, ud3, zd3, WS, PL, PT, DK, DK_S2Y, DK_S2V, nm, cont)
    _resp_stage(DK, a, PL, PT, pl3, pt3, False, hs, DK_O4Y, DK_O4V, DK_S4Y, DK_S4V, om, xi, Mm, nm)
    u4 = u + hs * ud3
    z4 = z + hs * zd3
    ud4 = ud + hs * k3u
    zd4 = zd + hs * k3z
    k4u, k4z, pl4, pt4, L, Lt, espr, fcv = _eval1_body(a, u4, z4, ud4, zd4, WS, PL, PT, DK, DK_S4Y, DK_S4V, nm, cont)
    w = hs / 6.0
    for i in range(nm):
        ys = DK[DK_ZSY, i]
        vs = DK[DK_ZSV, i]
        ka = _modal_acc(-(pl4 * PL[i, a] + pt4 * PT[i, a]), Mm[i], xi[i], om[i], ys, vs)
        DK[DK_ZEY, i] = DK[DK_ZTY, i] + w * (DK[DK_ZAY, i] + vs)
        DK[DK_ZEV, i] = DK[DK_ZTV, i] + w * (DK[DK_ZAV, i] + ka)
        DK[DK_S4Y, i] = DK[DK_O4Y, i] + DK[DK_ZEY, i]
        DK[DK_S4V, i] = DK[DK_O4V, i] + DK[DK_ZEV, i]
    return (u + w * (ud + 2.0 * ud2 + 2.0 * ud3 + ud4), z + w * (zd + 2.0 * zd2 + 2.0 * zd3 + zd4),
            ud + w * (ku + 2.0 * k2u + 2.0 * k3u + k4u), zd + w * (kz + 2.0 * k2z + 2.0 * k3z + k4z))


@njit(cache=True, nogil=True, error_model="numpy")
def _accel_here(DK, th, h, a, PL, PT, pl, pt, rzy, rzv, rA, om, xi, Mm, nm):
    """Modal accelerations of the deck walker a stands on at step fraction th, into row
    rA: the interpolant of the rest of the deck plus a's own response (rows rzy, rzv:
    its state there, under a's leg loads pl, pt). Rows DK_O2Y, DK_O2V serve as scratch."""
    _deck_at(DK, th, h, nm, DK_O2Y, DK_O2V, rA)
    for i in range(nm):
        DK[rA, i] += _modal_acc(-(pl * PL[i, a] + pt * PT[i, a]), Mm[i], xi[i], om[i], DK[rzy, i],
                                DK[rzv, i])


@njit(cache=True, nogil=True, error_model="numpy")
def _repair(a, event, t, h, cont, gait_mode, WS, PL, PT, DK, PF, wk, act, walkers, EVLOG, C, deck, nm, kind,
            span, ends, scratch):
    """Re-integrate walker (slot) a through its events of the step [t, t + h].

    The whole system took the step with a's contact as at its start; a's event
    function changed sign (event = (kind, fraction, slope there)). walkers: (PD, PI);
    deck: (omega, xi, modal masses, shape table); ends: the deck's (Y, V, A) at the
    step's start and end as the whole system took it. The deck's
    response to a's load as the step took it is recomputed (RK4 from rest with a's
    loads at the step's own stages) and taken out of the deck's motion; what is left
    (the response to everything else, smooth over the step) is prescribed to a by
    its quintic Hermite interpolant. a is then integrated together with its own
    deck response by RK4 substeps to each event instant (Newton-polished on the
    substep's residual), its contact switched, and on to the end of the step. The
    difference of a's two responses at the end (and of its end load) is added to
    the deck's corrections (rows DK_CY, DK_CV, DK_CA of DK). a's end state, end
    derivatives and leg outputs replace the step's in WS. Returns the fraction of a
    gait-mode stop (a's state at the stop in rows 10-13 of WS, the deck there in rows
    DK_S1Y, DK_S1V of DK), else -1.
    """
    ev, th, gp = event
    # (unowned copies: no reference counting on the views below, see _unowned)
    PD, PI = _unowned(walkers[0]), _unowned(walkers[1])
    om, xi, Mm, tab = _unowned(deck[0]), _unowned(deck[1]), _unowned(deck[2]), _unowned(deck[3])
    Yb, Vb, A0, Y1, V1, DA = (_unowned(ends[0]), _unowned(ends[1]), _unowned(ends[2]), _unowned(ends[3]),
                              _unowned(ends[4]), _unowned(ends[5]))
    WS, PL, PT, DK, PF, wk, act = (_unowned(WS), _unowned(PL), _unowned(PT), _unowned(DK), _unowned(PF),
                                   _unowned(wk), _unowned(act))
    EVLOG, C, scratch = _unowned(EVLOG), _unowned(C), _unowned(scratch)
    diag = C.shape[0] > NC
    l0 = WS[WS_L0, a]
    sn = WS[WS_SIN, a]
    cs = WS[WS_COS, a]
    u = WS[WS_U, a]
    z = WS[WS_Z, a]
    ud = WS[WS_UD, a]
    zd = WS[WS_ZD, a]
    ku = WS[WS_K1U, a]
    kz = WS[WS_K1Z, a]
    # ---- a's response as the step took it: the deck at the step's RK4 stages ----
    for i in range(nm):
        v2 = Vb[i] + 0.5 * h * A0[i]
        v3 = Vb[i] + 0.5 * h * DK[DK_STAGE_A + 1, i]
        DK[DK_S1Y, i] = Yb[i]
        DK[DK_S1V, i] = Vb[i]
        DK[DK_S2Y, i] = Yb[i] + 0.5 * h * Vb[i]
        DK[DK_S2V, i] = v2
        DK[DK_S3Y, i] = Yb[i] + 0.5 * h * v2
        DK[DK_S3V, i] = v3
        DK[DK_S4Y, i] = Yb[i] + h * v3
        DK[DK_S4V, i] = Vb[i] + h * DK[DK_STAGE_A + 2, i]
        DK[DK_QE, i] = -(WS[WS_PLZ, a] * PL[i, a] + WS[WS_PTZ, a] * PT[i, a])
        DK[DK_ZPY, i] = 0.0
        DK[DK_ZPV, i] = 0.0
        DK[DK_ZTY, i] = 0.0
        DK[DK_ZTV, i] = 0.0
    k1u, k1z, pl, pt, l_1, lt_1, espr_1, fc_1 = _eval1(a, u, z, ud, zd, WS, PL, PT, DK, DK_S1Y, DK_S1V, nm, cont)
    PF[PF_LEAD, 0] = pl
    PF[PF_TRAIL, 0] = pt
    _rk4_loads(a, u, z, ud, zd, ku, kz, h, WS, PL, PT, DK, nm, cont, PF)
    _rk4_modal_load(DK, DK_ZPY, DK_ZPV, a, PL, PT, PF, h, om, xi, Mm, nm)
    # ---- the rest of the deck's motion over the step: its interpolant ----
    # (its start and end data, in rows DK_TA and _O* before _deck_coeffs reads them)
    for i in range(nm):
        DK[DK_TA, i] = A0[i] + (pl * PL[i, a] + pt * PT[i, a]) / Mm[i]
        DK[DK_O2Y, i] = Y1[i] - DK[DK_ZPY, i]
        DK[DK_O2V, i] = V1[i] - DK[DK_ZPV, i]
        DK[DK_O4Y, i] = DA[i] - _modal_acc(DK[DK_QE, i], Mm[i], xi[i], om[i], DK[DK_ZPY, i], DK[DK_ZPV, i])
    _deck_coeffs(DK, Yb, Vb, DK[DK_TA], DK[DK_O2Y], DK[DK_O2V], DK[DK_O4Y], h, nm)
    # ---- a with its own response through its events ----
    tau = 0.0
    ue, ze, ude, zde = u, z, ud, zd
    kue, kze, ple, pte, Le, Lte, espre, fcee = k1u, k1z, pl, pt, l_1, lt_1, espr_1, fc_1
    for i in range(nm):
        DK[DK_ZEY, i] = 0.0
        DK[DK_ZEV, i] = 0.0
    while True:
        if th > 0.0:
            H = (1.0 - tau) * h
            xf = WS[WS_XT, a] if ev == EV_TO else WS[WS_XL, a]
            npol = 0
            while True:
                te = tau + th * (1.0 - tau)
                hc = th * H
                ue, ze, ude, zde = _rk4_az(a, u, z, ud, zd, ku, kz, pl, pt, tau, hc, h, WS, PL, PT, DK, nm,
                                           cont, om, xi, Mm)
                g = _g_state(ev, ue, ze, l0, sn, cs, xf, DK[DK_S4Y], nm, kind, tab, span, PT, a)
                thn = _newton_polish(th, g, gp, npol)
                if thn >= 0.0:
                    th = thn
                    npol += 1
                    if diag:
                        C[NC + 1] += 1
                    continue
                break
            if abs(g) > _EV_TOL:
                C[C_ROOT_FAIL] += 1
            if diag:
                C[NC] = max(C[NC], np.int64(min(abs(g), 1.0) * 1e18))
            _copy_rows(DK, DK_ZEY, DK_ZEV, DK_ZTY, DK_ZTV, nm)
            # the deck under a at the event (rows _S1*: at tau already when th = 0)
            _copy_rows(DK, DK_S4Y, DK_S4V, DK_S1Y, DK_S1V, nm)
            u, z, ud, zd = ue, ze, ude, zde
            tau = te
        C[C_EVENTS_LOCATED] += 1
        _switch(a, ev, t + tau * h, u, z, WS, PL, PT, PD, PI, act, EVLOG, C, DK[DK_S1Y], nm, kind, tab, span,
                scratch)
        if C[C_STOP] != 0:
            WS[WS_U1, a] = u
            WS[WS_Z1, a] = z
            WS[WS_UD1, a] = ud
            WS[WS_ZD1, a] = zd
            return tau
        # first stage of the rest of the step, with the new contact
        ku, kz, pl, pt, L, Lt, espr, fcv = _eval1(a, u, z, ud, zd, WS, PL, PT, DK, DK_S1Y, DK_S1V, nm, cont)
        if 1.0 - tau <= 1e-12:
            kue, kze, ple, pte, Le, Lte, espre, fcee = ku, kz, pl, pt, L, Lt, espr, fcv
            break
        # the deck's acceleration under a at the event, with a's new load (start of the rest)
        _accel_here(DK, tau, h, a, PL, PT, pl, pt, DK_ZTY, DK_ZTV, DK_TA, om, xi, Mm, nm)
        # the rest of the step in one substep, its end derivatives, and a's next event
        hr = (1.0 - tau) * h
        ue, ze, ude, zde = _rk4_az(a, u, z, ud, zd, ku, kz, pl, pt, tau, hr, h, WS, PL, PT, DK, nm, cont,
                                   om, xi, Mm)
        kue, kze, ple, pte, Le, Lte, espre, fcee = _eval1(a, ue, ze, ude, zde, WS, PL, PT, DK, DK_S4Y, DK_S4V,
                                                         nm, cont)
        # a's next event in the rest (the deck under a at its end: rows _S4*, DK_EA)
        _accel_here(DK, 1.0, h, a, PL, PT, ple, pte, DK_ZEY, DK_ZEV, DK_EA, om, xi, Mm, nm)
        ev2, th2, gp2 = _screen_walker(a, gait_mode, True, hr, WS, PD, act, (u, z, ud, zd, ku, kz),
                                       (ue, ze, ude, zde, kue, kze, Lte),
                                       (DK[DK_S1Y], DK[DK_S1V], DK[DK_TA], DK[DK_S4Y], DK[DK_S4V], DK[DK_EA]),
                                       np.inf, np.inf, wk, nm, kind, tab, span, PT)
        if ev2 < 0:
            _copy_rows(DK, DK_ZEY, DK_ZEV, DK_ZTY, DK_ZTV, nm)
            break
        ev = ev2
        th = th2
        gp = gp2
    WS[WS_U1, a] = ue
    WS[WS_Z1, a] = ze
    WS[WS_UD1, a] = ude
    WS[WS_ZD1, a] = zde
    WS[WS_DUDD, a] = kue
    WS[WS_DZDD, a] = kze
    WS[WS_PLZ, a] = ple
    WS[WS_PTZ, a] = pte
    WS[WS_LL, a] = Le
    WS[WS_LT, a] = Lte
    WS[WS_ESPR, a] = espre
    WS[WS_FCE, a] = fcee
    # ---- the deck's correction for a's repaired load history ----
    for i in range(nm):
        dY = DK[DK_ZTY, i] - DK[DK_ZPY, i]
        dV = DK[DK_ZTV, i] - DK[DK_ZPV, i]
        qe = -(ple * PL[i, a] + pte * PT[i, a])
        DK[DK_CY, i] += dY
        DK[DK_CV, i] += dV
        DK[DK_CA, i] += _modal_acc(qe - DK[DK_QE, i], Mm[i], xi[i], om[i], dY, dV)
    return -1.0


# ---- scalar physics, each written once ---------------------------------------------
# (inline="always": Numba splices them into each caller, whose fast-math flags they then
# share, so that every site computes exactly what it computed when written out there)

@njit(cache=True, nogil=True, inline="always")
def _tip_height(z, l0, sn):
    """Height of the swing-leg tip held at the angle of attack, above z = 0. [m]"""
    return z - l0 * sn


@njit(cache=True, nogil=True, inline="always")
def _tip_x(u, l0, cs):
    """Horizontal position of the swing-leg tip held at the angle of attack. [m]"""
    return u + l0 * cs


@njit(cache=True, nogil=True, inline="always")
def _tip_gap(z, l0, sn, w_tip):
    """The swing-leg tip's height over the deck, w_tip the deck's deflection under it: the
    touch-down event function. [m]"""
    return _tip_height(z, l0, sn) - w_tip


@njit(cache=True, nogil=True, inline="always")
def _leg_length(u, z, xf, wf):
    """Length of a leg from its foot at (xf, wf) to the COM at (u, z). [m]"""
    rx = u - xf
    rz = z - wf
    return math.sqrt(rx * rx + rz * rz)


@njit(cache=True, nogil=True, inline="always")
def _walker_energy(m, ud, zd, z, espr):
    """Mechanical energy of a walker (paper eq. 6, z absolute), its legs' spring energy espr. [J]"""
    return 0.5 * m * (ud * ud + zd * zd) + m * G * z + espr


@njit(cache=True, nogil=True, inline="always")
def _paper_control(e0, E, du):
    """The paper's control force (eq. 5): the energy deficit over the coming horizontal travel du. [N]"""
    return (e0 - E) / du if du > 1e-12 else 0.0


@njit(cache=True, nogil=True, inline="always")
def _held_force(paper, cont, dt, m, ud, zd, z, espr, e0, fce):
    """The control force held over the coming grid step: the paper's (eq. 5, du = u' dt),
    the continuous law's last value fce, or none. [N]"""
    if paper:
        return _paper_control(e0, _walker_energy(m, ud, zd, z, espr), ud * dt)
    if cont:
        return fce
    return 0.0


@njit(cache=True, nogil=True, inline="always")
def _walks_on(z, ud, zd, l0, sn, L_stance, single, xl, xt, u, span, top):
    """A walker plainly walking on after a grid step, so that the end-of-step checks
    (:func:`_stumble_reason`, leaving the deck) cannot fire for it: COM above l0 / 2 and
    moving forward, the stance (leading) leg compressed, not descending with the swing
    tip within reach of the deck (top: :func:`_deck_top`), not past the far end.
    Branch-free (selects), so that the loop over a crowd vectorises."""
    walks = (z >= 0.5 * l0) & (ud > 0.0) & (L_stance < l0)
    near = single & (zd < 0.0) & (_tip_height(z, l0, sn) <= top)
    xmin = xl if single else min(xl, xt)
    past = (u > span) & (xmin > span)
    return walks & (not near) & (not past)


@njit(cache=True, nogil=True, inline="always")
def _control_work(fc, u, ugrid, span, w, w_deck):
    """A walker's control work over a grid step, the held force fc times its horizontal
    travel u - ugrid, added to its total w and, if it was on the deck at the step's
    start, to w_deck. Returns (w, w_deck). [J]"""
    dw = fc * (u - ugrid)
    return w + dw, (w_deck + dw if (ugrid >= 0.0) & (ugrid <= span) else w_deck)


@njit(cache=True, nogil=True, inline="always")
def _deck_statistics(on, fc, grf, dt, t_deck, f_sum, f_max, grf_max):
    """A walker's statistics on the deck after a grid point (unchanged when it is not on
    the deck, ``on`` False): time on the deck, sum of the control force times dt, largest
    |control force|, largest total vertical ground reaction. Branch-free (selects), so
    that the loop over a crowd vectorises."""
    afc = abs(fc)
    return ((t_deck + dt if on else t_deck), (f_sum + fc * dt if on else f_sum),
            (afc if on & (afc > f_max) else f_max), (grf if on & (grf > grf_max) else grf_max))


@njit(cache=True, nogil=True, inline="always")
def _newmark_leg_tangent(rx, rz, k, l0, c):
    """One leg's contribution to the 2x2 stiffness and damping tangent of the Newmark
    iteration matrix: (kxx, kxz, kzz, cxx, cxz, czz) for a leg from foot to COM (rx, rz)."""
    L = math.sqrt(rx * rx + rz * rz)
    ex = rx / L
    ezz = rz / L
    fa_l = k * (l0 - L) / L
    return (k * ex * ex - fa_l * (1.0 - ex * ex), k * ex * ezz + fa_l * ex * ezz,
            k * ezz * ezz - fa_l * (1.0 - ezz * ezz), c * ex * ex, c * ex * ezz, c * ezz * ezz)


@njit(cache=True, nogil=True, inline="always")
def _stumble_reason(z, ud, zd, l0, L_stance, single, descending_below_deck):
    """Why a walker stumbles at a grid point (R_NONE if it walks on): the COM below
    l0 / 2, stopped or walking backwards, the stance leg at rest length in single
    support (take-off: running), the leading leg at rest length in double support
    (flight), or descending with the swing-leg tip already below the deck."""
    if z < 0.5 * l0:
        return R_LOW
    if ud <= 0.0:
        return R_STOPPED
    if single:
        if L_stance >= l0:
            return R_TAKEOFF
        if descending_below_deck:
            return R_CLEARANCE
        return R_NONE
    if L_stance >= l0:
        return R_FLIGHT
    return R_NONE


@njit(cache=True, nogil=True, inline="always")
def _newton_polish(th, g, gp, npol):
    """The next event fraction from a Newton step on the substep's residual g (slope gp of
    the interpolant), or -1 when no polish is needed or possible (|g| within _EV_TOL,
    8 steps made, a flat slope, or a step leaving (0, 1])."""
    if abs(g) > _EV_TOL and npol < 8 and gp != 0.0:
        thn = th - g / gp
        if thn > 0.0 and thn <= 1.0:
            return thn
    return -1.0


@njit(cache=True, nogil=True, inline="always")
def _screen_walker(a, gait_mode, allow_slip, h, WS, PD, act, s0, s1, ends, bnd0, bnd1, wk, nm, kind, tab, span,
                   PT):
    """The event screen of walker (slot) a over an interval of length h: its event function
    (swing-tip gap in single support, or its mid-stance in gait mode; the trailing leg's
    length in double support) crosses from > 0 to <= 0 between the interval's states:
    s0 = (u, z, u', z', u'', z'') at the start, s1 = (u, z, u', z', u'', z'', trailing leg's
    length) at the end, ends = (Y, V, A at the start, Y, V, A at the end) of the deck.
    bnd0, bnd1 bound w over the deck from above at both ends (:func:`_deck_top`: a tip
    higher cannot touch down).
    (States come as tuples: a call of more than 30 arguments compiles to a *args call,
    which Numba cannot inline.) Returns (kind, fraction, slope dg/dfraction) with
    wk filled for the search; kind -1 without a crossing; fraction 0 when the function
    starts a rounding-level step below zero and ``allow_slip`` (repair mode), 1 when the
    interpolant does not resolve a sign change of rounding-level |g|."""
    u0, z0, ud0, zd0, k0u, k0z = s0
    u1, z1, ud1, zd1, k1u, k1z, lt1 = s1
    Y0, V0, A0, Y1, V1, A1 = ends
    l0 = WS[WS_L0, a]
    sn = WS[WS_SIN, a]
    cs = WS[WS_COS, a]
    xf = 0.0
    g0 = 1.0
    g_start = 0.0  # the event function at the ends where computed here (0 and 1: unknown)
    g_end = 1.0
    if WS[WS_DS, a] == 0.0:
        if gait_mode and PD[A_NTD, act[a]] >= 1.0:
            ev = EV_VLO
            xf = WS[WS_XL, a]
            if xf - u1 > 0.0 or xf - u0 <= 0.0:
                return -1, 0.0, 0.0
        else:
            if zd1 >= 0.0:
                return -1, 0.0, 0.0
            ev = EV_TD
            hz1 = _tip_height(z1, l0, sn)
            if hz1 > bnd1:
                return -1, 0.0, 0.0
            g_end = _tip_gap(z1, l0, sn, _w_at(_tip_x(u1, l0, cs), Y1, nm, kind, tab, span))
            if g_end > 0.0:
                return -1, 0.0, 0.0
            hz0 = _tip_height(z0, l0, sn)
            if hz0 <= bnd0:
                g0 = _tip_gap(z0, l0, sn, _w_at(_tip_x(u0, l0, cs), Y0, nm, kind, tab, span))
                g_start = g0
    else:
        ev = EV_TO
        xf = WS[WS_XT, a]
        if l0 - lt1 > 0.0:
            return -1, 0.0, 0.0
        g0 = l0 - _leg_length(u0, z0, xf, _modal_sum(PT, a, Y0, nm))
        g_start = g0
    if g0 <= 0.0:
        if allow_slip and g0 > -_EV_SLIP:
            return ev, 0.0, 0.0
        return -1, 0.0, 0.0
    wk[WK_U0] = u0
    wk[WK_UD0] = ud0
    wk[WK_UDD0] = k0u
    wk[WK_U1] = u1
    wk[WK_UD1] = ud1
    wk[WK_UDD1] = k1u
    wk[WK_Z0] = z0
    wk[WK_ZD0] = zd0
    wk[WK_ZDD0] = k0z
    wk[WK_Z1] = z1
    wk[WK_ZD1] = zd1
    wk[WK_ZDD1] = k1z
    wk[WK_L0] = l0
    wk[WK_SIN] = sn
    wk[WK_COS] = cs
    wk[WK_XF] = xf
    th, gp = _locate(ev, h, wk, Y0, V0, A0, Y1, V1, A1, nm, kind, tab, span, PT, a, g_start, g_end)
    if th < 0.0:
        # the interpolant does not resolve the sign change (|g| at the rounding level
        # at an end): take the end of the interval
        return ev, 1.0, 0.0
    return ev, th, gp


# ---- the blocks of a grid step (_steps), each called from one place ----------------

@njit(cache=True, nogil=True, inline="always")
def _grid_point(rec_now, t, dt, n, paper, cont, span, WS, WV, deck, Yb, Vb, DK, DV, phi_st, ST, ring, top, rec,
                rec_ped, PD, PI, pos, C, flat_rows, W1):
    """Bookkeeping at a grid point: every walker's energy and control force (paper eq. 5
    with du = u' dt, held over the step; the first stage corrected for it), its
    statistics on the deck; the station statistics (peaks, sums of squares, the running
    RMS over ring's window); the records (rec_now: this grid point is recorded); the step
    counters. A crowd with rows of the fixed length _S (flat_rows) takes the walkers' part
    in one loop over the flat view W1 (:func:`_grid_walkers_flat`)."""
    su = WV[WS_U]
    sz = WV[WS_Z]
    sud = WV[WS_UD]
    szd = WV[WS_ZD]
    kudd = WV[WS_K1U]
    plz_ = WV[WS_PLZ]
    ptz_ = WV[WS_PTZ]
    espr_ = WV[WS_ESPR]
    fce_ = WV[WS_FCE]
    m_ = WV[WS_M]
    im_ = WV[WS_IM]
    e0_ = WV[WS_E0]
    fc_ = WV[WS_FC]
    atdeck_ = WV[WS_TDECK]
    afsum_ = WV[WS_FSUM]
    afmax_ = WV[WS_FMAX]
    agrf_ = WV[WS_GRFMAX]
    ugrid_ = WV[WS_UGRID]
    if flat_rows:
        _grid_walkers_flat(n, dt, paper, cont, span, W1)
    else:
        for a in range(n):
            u = su[a]
            fc = _held_force(paper, cont, dt, m_[a], sud[a], szd[a], sz[a], espr_[a], e0_[a], fce_[a])
            if paper:
                # first stage with the new force (it was evaluated with the old one)
                kudd[a] += (fc - fc_[a]) * im_[a]
            fc_[a] = fc
            ugrid_[a] = u
            if n < _NVEC:
                atdeck_[a], afsum_[a], afmax_[a], agrf_[a] = _deck_statistics(
                    (u >= 0.0) & (u <= span), fc, plz_[a] + ptz_[a], dt, atdeck_[a], afsum_[a], afmax_[a], agrf_[a])
        if n >= _NVEC:
            # (a second loop for a crowd: with the selects of _deck_statistics it vectorises;
            # one walker would pay more for the vector loop's checks than for its work)
            for a in range(n):
                u = ugrid_[a]
                atdeck_[a], afsum_[a], afmax_[a], agrf_[a] = _deck_statistics(
                    (u >= 0.0) & (u <= span), fc_[a], plz_[a] + ptz_[a], dt, atdeck_[a], afsum_[a], afmax_[a],
                    agrf_[a])
    _grid_stations(rec_now, t, n, span, WS, WV, deck, Yb, Vb, DV, phi_st, ST, ring, top, rec, rec_ped, PD, PI, pos, C)


@njit(cache=True, nogil=True, inline="always")
def _grid_walkers_flat(n, dt, paper, cont, span, W1):
    """The walkers' part of :func:`_grid_point` for a crowd with rows of the fixed length
    _S, in one loop over the flat view W1 (row r of slot a at r * _S + a): at that
    compile-time stride LLVM proves the 17 rows independent and vectorises the loop
    without runtime alias checks (over row views it takes two loops, the second
    vectorised behind checks: 1.7x the cycles at 40 walkers). The same arithmetic."""
    for a in range(n):
        u = W1[WS_U * _S + a]
        fc = _held_force(paper, cont, dt, W1[WS_M * _S + a], W1[WS_UD * _S + a], W1[WS_ZD * _S + a],
                         W1[WS_Z * _S + a], W1[WS_ESPR * _S + a], W1[WS_E0 * _S + a], W1[WS_FCE * _S + a])
        if paper:
            W1[WS_K1U * _S + a] += (fc - W1[WS_FC * _S + a]) * W1[WS_IM * _S + a]
        W1[WS_FC * _S + a] = fc
        W1[WS_UGRID * _S + a] = u
        (W1[WS_TDECK * _S + a], W1[WS_FSUM * _S + a], W1[WS_FMAX * _S + a],
         W1[WS_GRFMAX * _S + a]) = _deck_statistics(
            (u >= 0.0) & (u <= span), fc, W1[WS_PLZ * _S + a] + W1[WS_PTZ * _S + a], dt, W1[WS_TDECK * _S + a],
            W1[WS_FSUM * _S + a], W1[WS_FMAX * _S + a], W1[WS_GRFMAX * _S + a])


@njit(cache=True, nogil=True, inline="always")
def _grid_stations(rec_now, t, n, span, WS, WV, deck, Yb, Vb, DV, phi_st, ST, ring, top, rec, rec_ped, PD, PI, pos,
                   C):
    """The second half of _grid_point, after the walkers': the station statistics, the
    records and the step counters."""
    nm = deck[0].shape[0]
    nst = phi_st.shape[0]
    nwin = ring.shape[0]
    REC_T, REC_ST, REC_YV, REC_N, REC_P = rec
    n_rec_max = REC_T.shape[0]
    n_rec_p = REC_P.shape[0]
    su = WV[WS_U]
    A0 = DV[DK_A0]
    # deck response at stations
    ir = C[C_RING]
    for s in range(nst):
        w, acc = _station_sample(ST, ring, ir, s, nwin, phi_st, Yb, A0, nm)
        if rec_now:
            nr = C[C_NREC]
            if nr < n_rec_max:
                REC_ST[nr, 2 * s] = w
                REC_ST[nr, 2 * s + 1] = acc
    if nwin > 0:
        C[C_RING] = ir + 1 if ir + 1 < nwin else 0
        C[C_NRING] += 1
        _station_window(ST, ring, C[C_RING], C[C_NRING], nwin, nst, top)
    if rec_now:
        nr = C[C_NREC]
        if nr < n_rec_max:
            ndeck = 0
            for a in range(n):
                if su[a] >= 0.0 and su[a] <= span:
                    ndeck += 1
            REC_T[nr] = t
            REC_N[nr] = ndeck
            for i in range(nm):
                REC_YV[nr, i] = Yb[i]
                REC_YV[nr, nm + i] = Vb[i]
                REC_YV[nr, 2 * nm + i] = A0[i]
            if rec_ped >= 0 and nr < n_rec_p:
                _record_walker(nr, rec_ped, WS, PD, PI, pos, REC_P)
            C[C_NREC] = nr + 1
    C[C_STEPS] += 1
    C[C_PEDSTEPS] += n


@njit(cache=True, nogil=True, inline="always")
def _record_walker(nr, j, WS, PD, PI, pos, REC_P):
    """Row nr of the record of walker j (NaN but its phase while it is off the deck)."""
    ph_j = PI[I_PHASE, j]
    REC_P[nr, RP_PHASE] = ph_j
    if ph_j == PH_SINGLE or ph_j == PH_DOUBLE:
        a = pos[j]
        lead = PI[I_LEAD, j]
        gl = WS[WS_PLZ, a]
        gt = WS[WS_PTZ, a] if ph_j == PH_DOUBLE else 0.0
        g0 = gl if lead == 0 else gt
        g1 = gt if lead == 0 else gl
        REC_P[nr, RP_U] = WS[WS_U, a]
        REC_P[nr, RP_Z] = WS[WS_Z, a]
        REC_P[nr, RP_UD] = WS[WS_UD, a]
        REC_P[nr, RP_ZD] = WS[WS_ZD, a]
        REC_P[nr, RP_UDD] = WS[WS_K1U, a]
        REC_P[nr, RP_ZDD] = WS[WS_K1Z, a]
        REC_P[nr, RP_GRF0] = g0 * PD[F_ON0, j]
        REC_P[nr, RP_GRF1] = g1 * PD[F_ON1, j]
        REC_P[nr, RP_FC] = WS[WS_FC, a]
        REC_P[nr, RP_E] = _walker_energy(WS[WS_M, a], WS[WS_UD, a], WS[WS_ZD, a], WS[WS_Z, a], WS[WS_ESPR, a])
        REC_P[nr, RP_LEAD] = lead
        REC_P[nr, RP_X0] = PD[F_X0, j] if PD[F_ON0, j] > 0 else np.nan
        REC_P[nr, RP_X1] = PD[F_X1, j] if PD[F_ON1, j] > 0 else np.nan
    else:
        for r in range(NRP):
            if r != RP_PHASE:
                REC_P[nr, r] = np.nan


@njit(cache=True, nogil=True, inline="always")
def _interval_start(rk4, h, n, nv, WS, WV, DK, DV, deck, Yb, Vb, PL, PT):
    """The start of an interval's integration: RK4's end-state accumulators and second
    stage from the first; Newmark's frozen iteration matrix (diagonal for the modes, the
    2x2 leg tangent for each walker) and its starting iterate."""
    om, xi, Mm, tab = deck
    nm = om.shape[0]
    su = WV[WS_U]
    sz = WV[WS_Z]
    sud = WV[WS_UD]
    szd = WV[WS_ZD]
    kudd = WV[WS_K1U]
    kzdd = WV[WS_K1Z]
    A0 = DV[DK_A0]
    if rk4:
        eu = WV[WS_SU]
        ez = WV[WS_SZ]
        eud = WV[WS_SUD]
        ezd = WV[WS_SZD]
        u1 = WV[WS_U1]
        z1 = WV[WS_Z1]
        ud1 = WV[WS_UD1]
        zd1 = WV[WS_ZD1]
        Y1 = DV[DK_Y1]
        V1 = DV[DK_V1]
        SY = DV[DK_SY]
        SV = DV[DK_SV]
        wgt = h / 6.0
        cn = 0.5 * h
        for a in range(nv):
            u1[a] = su[a] + wgt * sud[a]
            z1[a] = sz[a] + wgt * szd[a]
            ud1[a] = sud[a] + wgt * kudd[a]
            zd1[a] = szd[a] + wgt * kzdd[a]
        for a in range(nv):
            eu[a] = su[a] + cn * sud[a]
            ez[a] = sz[a] + cn * szd[a]
            eud[a] = sud[a] + cn * kudd[a]
            ezd[a] = szd[a] + cn * kzdd[a]
        for i in range(nm):
            Y1[i] = Yb[i] + wgt * Vb[i]
            V1[i] = Vb[i] + wgt * A0[i]
            SY[i] = Yb[i] + cn * Vb[i]
            SV[i] = Vb[i] + cn * A0[i]
        return
    ab = DV[DK_NMA]
    sb = DV[DK_NMS]
    ap0 = WV[WS_NMA_U]
    ap1 = WV[WS_NMA_Z]
    for i in range(nm):
        ab[i] = A0[i]
        sb[i] = 1.0 + h * xi[i] * om[i] + 0.25 * h * h * om[i] * om[i]
    for a in range(n):
        ap0[a] = kudd[a]
        ap1[a] = kzdd[a]
        # tangent at the start of the step
        m = WS[WS_M, a]
        k = WS[WS_K, a]
        l0 = WS[WS_L0, a]
        c = WS[WS_C, a]
        kxx, kxz, kzz, cxx, cxz, czz = _newmark_leg_tangent(su[a] - WS[WS_XL, a], sz[a] - _modal_sum(PL, a, Yb, nm),
                                                            k, l0, c)
        if WS[WS_DS, a] > 0.0:
            t0, t1, t2, t3, t4, t5 = _newmark_leg_tangent(su[a] - WS[WS_XT, a], sz[a] - _modal_sum(PT, a, Yb, nm),
                                                          k, l0, c)
            kxx += t0
            kxz += t1
            kzz += t2
            cxx += t3
            cxz += t4
            czz += t5
        s11 = 1.0 + (0.5 * h * cxx + 0.25 * h * h * kxx) / m
        s12 = (0.5 * h * cxz + 0.25 * h * h * kxz) / m
        s22 = 1.0 + (0.5 * h * czz + 0.25 * h * h * kzz) / m
        det = s11 * s22 - s12 * s12
        WS[WS_NMI00, a] = s22 / det
        WS[WS_NMI01, a] = -s12 / det
        WS[WS_NMI10, a] = -s12 / det
        WS[WS_NMI11, a] = s11 / det


@njit(cache=True, nogil=True, inline="always")
def _walker_state(WV, r):
    """The four rows (u, z, u', z') of a walker state starting at row r of WS, as views."""
    return WV[r], WV[r + 1], WV[r + 2], WV[r + 3]


@njit(cache=True, nogil=True, inline="always")
def _copy_state(src, dst, nv, sy, sv, ty, tv, nm):
    """One state into another: the walkers' (u, z, u', z') rows src -> dst (slots < nv) and
    the modes' displacements and velocities (sy, sv) -> (ty, tv)."""
    su, sz, sud, szd = src
    du, dz, dud, dzd = dst
    for a in range(nv):
        du[a] = su[a]
        dz[a] = sz[a]
        dud[a] = sud[a]
        dzd[a] = szd[a]
    for i in range(nm):
        ty[i] = sy[i]
        tv[i] = sv[i]


@njit(cache=True, nogil=True, inline="always")
def _stage_state(stage, nv, WV, DV, Yb, Vb, nm):
    """The state the stage is evaluated at, where it is not already in the stage rows:
    the interval's start (first stage) or its end (the end derivatives)."""
    if stage == STAGE_START:
        _copy_state(_walker_state(WV, WS_U), _walker_state(WV, WS_SU), nv, Yb, Vb, DV[DK_SY], DV[DK_SV], nm)
    elif stage == STAGE_END:
        _copy_state(_walker_state(WV, WS_U1), _walker_state(WV, WS_SU), nv, DV[DK_Y1], DV[DK_V1], DV[DK_SY],
                    DV[DK_SV], nm)


@njit(cache=True, nogil=True, error_model="numpy", fastmath=_FM_SUM)
def _slot_loads(Q, fl, ft, PL, PT, nm, nv):
    """Q[i] = -sum over the slots a < nv of (fl[a] PL[i, a] + ft[a] PT[i, a]), every mode i:
    the modal loads of the legs' vertical forces. The kernel's one reduction compiled with
    reassociation (a vectorised sum, 3-4x faster than in order): only crowds of _NVEC
    walkers or more call it, and only the stand-alone run() walks crowds, so every
    compiled copy that executes it is the same (see _FM_WALKER)."""
    for i in range(nm):
        q = 0.0
        for a in range(nv):
            q += fl[a] * PL[i, a] + ft[a] * PT[i, a]
        Q[i] = -q


@njit(cache=True, nogil=True, error_model="numpy")
def _partition(n, WS, PL, PT, act, pos):
    """Order the slots a < n by support: the walkers in double support first (a
    two-pointer partition swapping every row of WS, the feet's mode shapes and the slot
    maps of the walkers moved). Returns their number. The crowd's evaluation then takes
    the walkers in single support, about 70 % of a crowd, through the stance leg alone.

    Called at the entry of :func:`_steps` (crowds in repair mode), not inlined; the arrays
    are _steps' unowned views, so the call counts no references."""
    i = 0
    j = n - 1
    while True:
        while i <= j and WS[WS_DS, i] != 0.0:
            i += 1
        while i <= j and WS[WS_DS, j] == 0.0:
            j -= 1
        if i >= j:
            return i
        _swap_slots(i, j, WS, PL, PT, act, pos)
        i += 1
        j -= 1


@njit(cache=True, nogil=True, error_model="numpy")
def _swap_slots(i, j, WS, PL, PT, act, pos):
    """Exchange slots i and j: every row of WS, the feet's mode shapes, the slot maps."""
    for r in range(NWS):
        x = WS[r, i]
        WS[r, i] = WS[r, j]
        WS[r, j] = x
    for r in range(PL.shape[0]):
        x = PL[r, i]
        PL[r, i] = PL[r, j]
        PL[r, j] = x
        x = PT[r, i]
        PT[r, i] = PT[r, j]
        PT[r, j] = x
    wi = act[i]
    wj = act[j]
    act[i] = wj
    act[j] = wi
    pos[wj] = i
    pos[wi] = j


@njit(cache=True, nogil=True, error_model="numpy")
def _keep_split(nd, n, WS, PL, PT, act, pos):
    """After repaired events: move every walker that touched down in a single-support slot
    (a >= nd) to a slot below nd whose walker is in single support. Returns False if there
    was none left (the caller then returns to run(), which partitions again). The boundary
    nd itself stays: the vectorised loops' bounds, and with them their runtime alias
    checks, are then invariant over the whole of _steps, which LLVM hoists out of the time
    loop (a boundary moved inside the loop made crowds 0.5-0.7x slower)."""
    b = 0
    top = min(nd, n)
    for a in range(nd, n):
        if WS[WS_DS, a] == 0.0:
            continue
        while b < top and WS[WS_DS, b] != 0.0:
            b += 1
        if b == top:
            return False
        _swap_slots(a, b, WS, PL, PT, act, pos)
        b += 1
    return True


@njit(cache=True, nogil=True, inline="always")
def _double_end(nd, nv):
    """The end of the slots evaluated with both legs: nd rounded up to a multiple of 8 (so
    that no walker falls into a vector loop's scalar remainder), at most nv."""
    return min(((nd + 7) // 8) * 8, nv)


@njit(cache=True, nogil=True, inline="always")
def _slot_ranges(n, rep, WS, PL, PT, act, pos):
    """The slot ranges of a call of _steps with n walkers: (nv, nd). Vectorised loops run
    over nv >= n slots (a multiple of 8), so that no walker falls into the scalar
    remainder of a vector loop; the extra slots hold copies of slot 0 with no mode shapes
    and are never read back (loads on the deck, events, statistics and checks run over
    the n walkers only). In repair mode the walkers in double support come first and the
    slots from nd on (all in single support) take the stance leg alone; else nd = nv."""
    nv = n
    nd = n
    if n >= _NVEC:
        nv = min(((n + 7) // 8) * 8, WS.shape[1])
        nd = nv
        if rep:
            nd = _double_end(_partition(n, WS, PL, PT, act, pos) + _SPLIT_SLACK, nv)
        for r in range(NWS):
            for a in range(n, nv):
                WS[r, a] = WS[r, 0]
        for i in range(PL.shape[0]):
            for a in range(n, nv):
                PL[i, a] = 0.0
                PT[i, a] = 0.0
    return nv, nd


@njit(cache=True, nogil=True, inline="always")
def _evaluate_crowd(stage, stats_pending, n, nv, nd, cont, WV, DV, PL, PT, nm):
    """:func:`_evaluate`'s walkers for a crowd (n >= _NVEC): vectorised loops over the
    slots, both legs over [0, nd), the stance leg alone over [nd, nv) (single support);
    the modal loads into Q."""
    eu = WV[WS_SU]
    ez = WV[WS_SZ]
    eud = WV[WS_SUD]
    ezd = WV[WS_SZD]
    dudd = WV[WS_DUDD]
    dzdd = WV[WS_DZDD]
    plz_ = WV[WS_PLZ]
    ptz_ = WV[WS_PTZ]
    wl_ = WV[WS_WL]
    wdl_ = WV[WS_WDL]
    wt_ = WV[WS_WT]
    wdt_ = WV[WS_WDT]
    im_ = WV[WS_IM]
    k_ = WV[WS_K]
    l0_ = WV[WS_L0]
    c_ = WV[WS_C]
    xl_ = WV[WS_XL]
    xt_ = WV[WS_XT]
    ds_ = WV[WS_DS]
    ltd_ = WV[WS_LTD]
    iden_ = WV[WS_IDEN]
    fc_ = WV[WS_FC]
    SY = DV[DK_SY]
    SV = DV[DK_SV]
    Q = DV[DK_Q]
    # slots [0, nd) hold the walkers in double support (and a few in single, to round
    # nd to a vector), [nd, nv) walkers in single support: their stance leg alone.
    # Those loops count in unsigned integers: a signed index from nd (of unknown sign)
    # carries Numba's negative-index wraparound, which stopped the vectoriser (and views
    # starting at nd, taken at every evaluation, cost more than the stance leg saved)
    und = np.uint64(nd)
    unv = np.uint64(nv)
    if nm > 0:
        y = SY[0]
        v = SV[0]
        for a in range(nd):
            p = PL[0, a]
            q = PT[0, a]
            wl_[a] = p * y
            wdl_[a] = p * v
            wt_[a] = q * y
            wdt_[a] = q * v
        for b in range(und, unv):
            p = PL[0, b]
            wl_[b] = p * y
            wdl_[b] = p * v
        for i in range(1, nm):
            y = SY[i]
            v = SV[i]
            for a in range(nd):
                p = PL[i, a]
                q = PT[i, a]
                wl_[a] += p * y
                wdl_[a] += p * v
                wt_[a] += q * y
                wdt_[a] += q * v
            for b in range(und, unv):
                p = PL[i, b]
                wl_[b] += p * y
                wdl_[b] += p * v
    else:
        for a in range(nv):
            wl_[a] = 0.0
            wdl_[a] = 0.0
            wt_[a] = 0.0
            wdt_[a] = 0.0
    # (LLVM vectorises these loops only with few arrays written in each:
    # the stage loop writes four, the extra outputs at the ends of an
    # interval come from a second pass)
    for a in range(nd):
        fx, fz, plz, ptz, L, Lt, pdiss, pdeck, espr = _legs_crowd(
            eu[a], ez[a], eud[a], ezd[a], xl_[a], wl_[a], wdl_[a], xt_[a], wt_[a], wdt_[a],
            k_[a], l0_[a], c_[a], ds_[a], ltd_[a], iden_[a])
        if cont:
            fcv = _f_continuous(pdiss, pdeck, eud[a])
        else:
            fcv = fc_[a]
        dudd[a] = (fx + fcv) * im_[a]
        dzdd[a] = fz * im_[a] - G
        plz_[a] = plz
        ptz_[a] = ptz
    for b in range(und, unv):
        fx, plz, L, pdiss, pdeck, espr = _stance_leg_crowd(eu[b], ez[b], eud[b], ezd[b], xl_[b],
                                                           wl_[b], wdl_[b], k_[b], l0_[b], c_[b])
        if cont:
            fcv = _f_continuous(pdiss, pdeck, eud[b])
        else:
            fcv = fc_[b]
        dudd[b] = (fx + fcv) * im_[b]
        dzdd[b] = plz * im_[b] - G
        plz_[b] = plz
        ptz_[b] = 0.0
    _evaluate_ends(stage, stats_pending, nv, nd, cont, WV)
    _slot_loads(Q, plz_, ptz_, PL, PT, nm, n)


@njit(cache=True, nogil=True, inline="always")
def _evaluate_ends(stage, stats_pending, nv, nd, cont, WV):
    """A crowd's extra outputs at the ends of an interval: leg lengths, spring energy and the
    control force of the evaluation (both legs over [0, nd), the stance leg over [nd, nv)),
    in a pass of their own (LLVM vectorises the stage loops only with few rows written)."""
    eu = WV[WS_SU]
    ez = WV[WS_SZ]
    eud = WV[WS_SUD]
    ezd = WV[WS_SZD]
    ll_ = WV[WS_LL]
    lt_ = WV[WS_LT]
    espr_ = WV[WS_ESPR]
    fce_ = WV[WS_FCE]
    wl_ = WV[WS_WL]
    wdl_ = WV[WS_WDL]
    wt_ = WV[WS_WT]
    wdt_ = WV[WS_WDT]
    k_ = WV[WS_K]
    l0_ = WV[WS_L0]
    c_ = WV[WS_C]
    xl_ = WV[WS_XL]
    xt_ = WV[WS_XT]
    ds_ = WV[WS_DS]
    ltd_ = WV[WS_LTD]
    iden_ = WV[WS_IDEN]
    fc_ = WV[WS_FC]
    und = np.uint64(nd)
    unv = np.uint64(nv)
    # (at the start of an interval after an event only the first stage is needed)
    ext = stage == STAGE_END or (stage == STAGE_START and stats_pending)
    if ext and cont:
        for a in range(nd):
            fx, fz, plz, ptz, L, Lt, pdiss, pdeck, espr = _legs_crowd(
                eu[a], ez[a], eud[a], ezd[a], xl_[a], wl_[a], wdl_[a], xt_[a], wt_[a], wdt_[a],
                k_[a], l0_[a], c_[a], ds_[a], ltd_[a], iden_[a])
            ll_[a] = L
            lt_[a] = Lt
            espr_[a] = espr
            fce_[a] = _f_continuous(pdiss, pdeck, eud[a])
        for b in range(und, unv):
            fx, plz, L, pdiss, pdeck, espr = _stance_leg_crowd(eu[b], ez[b], eud[b], ezd[b], xl_[b],
                                                               wl_[b], wdl_[b], k_[b], l0_[b], c_[b])
            ll_[b] = L
            espr_[b] = espr
            fce_[b] = _f_continuous(pdiss, pdeck, eud[b])
    elif ext:
        # leg lengths and spring energy only (no division); the single-support slots'
        # trailing-leg length is not needed (their screen tests the swing tip)
        for a in range(nd):
            L = _leg_length(eu[a], ez[a], xl_[a], wl_[a])
            Lt = _leg_length(eu[a], ez[a], xt_[a], wt_[a])
            dl = l0_[a] - L
            dtr = l0_[a] - Lt
            ll_[a] = L
            lt_[a] = Lt
            espr_[a] = 0.5 * k_[a] * (dl * dl + ds_[a] * (dtr * dtr))
            fce_[a] = fc_[a]
        for b in range(und, unv):
            L = _leg_length(eu[b], ez[b], xl_[b], wl_[b])
            dl = l0_[b] - L
            ll_[b] = L
            espr_[b] = 0.5 * k_[b] * (dl * dl)
            fce_[b] = fc_[b]


@njit(cache=True, nogil=True, inline="always")
def _flat_double(a, cont, keep, W1, P1, T1, y0, v0, y1, v1, y2, v2):
    """Slot a of _evaluate_flat's two-leg loop: the deck under both feet (3 modes, in the
    order of _evaluate_crowd's sums), both legs, the leg loads into their rows, and if keep
    the deck under the feet and the accelerations too (read after an evaluation at an
    interval's start or end only; RK4's stages 2-4 take the accelerations returned).
    W1, P1, T1: flat views of WS, PL, PT (row r of slot a at r * _S + a). Returns
    (u'', z'')."""
    p = P1[a]
    q = T1[a]
    wl = p * y0
    wdl = p * v0
    wt = q * y0
    wdt = q * v0
    p = P1[_S + a]
    q = T1[_S + a]
    wl += p * y1
    wdl += p * v1
    wt += q * y1
    wdt += q * v1
    p = P1[2 * _S + a]
    q = T1[2 * _S + a]
    wl += p * y2
    wdl += p * v2
    wt += q * y2
    wdt += q * v2
    if keep:
        W1[WS_WL * _S + a] = wl
        W1[WS_WDL * _S + a] = wdl
        W1[WS_WT * _S + a] = wt
        W1[WS_WDT * _S + a] = wdt
    uud = W1[WS_SUD * _S + a]
    im = W1[WS_IM * _S + a]
    fx, fz, plz, ptz, L, Lt, pdiss, pdeck, espr = _legs_crowd(
        W1[WS_SU * _S + a], W1[WS_SZ * _S + a], uud, W1[WS_SZD * _S + a], W1[WS_XL * _S + a], wl, wdl,
        W1[WS_XT * _S + a], wt, wdt, W1[WS_K * _S + a], W1[WS_L0 * _S + a], W1[WS_C * _S + a],
        W1[WS_DS * _S + a], W1[WS_LTD * _S + a], W1[WS_IDEN * _S + a])
    if cont:
        fcv = _f_continuous(pdiss, pdeck, uud)
    else:
        fcv = W1[WS_FC * _S + a]
    xdd = (fx + fcv) * im
    ydd = fz * im - G
    if keep:
        W1[WS_DUDD * _S + a] = xdd
        W1[WS_DZDD * _S + a] = ydd
    W1[WS_PLZ * _S + a] = plz
    W1[WS_PTZ * _S + a] = ptz
    return xdd, ydd


@njit(cache=True, nogil=True, inline="always")
def _flat_single(b, cont, keep, W1, P1, y0, v0, y1, v1, y2, v2):
    """Slot b of _evaluate_flat's stance-leg loop (single support): as _flat_double with the
    stance leg alone. (W1, P1 here start at the loop's first slot.) Returns (u'', z'')."""
    p = P1[b]
    wl = p * y0
    wdl = p * v0
    p = P1[_S + b]
    wl += p * y1
    wdl += p * v1
    p = P1[2 * _S + b]
    wl += p * y2
    wdl += p * v2
    if keep:
        W1[WS_WL * _S + b] = wl
        W1[WS_WDL * _S + b] = wdl
    uud = W1[WS_SUD * _S + b]
    im = W1[WS_IM * _S + b]
    fx, plz, L, pdiss, pdeck, espr = _stance_leg_crowd(
        W1[WS_SU * _S + b], W1[WS_SZ * _S + b], uud, W1[WS_SZD * _S + b], W1[WS_XL * _S + b], wl, wdl,
        W1[WS_K * _S + b], W1[WS_L0 * _S + b], W1[WS_C * _S + b])
    if cont:
        fcv = _f_continuous(pdiss, pdeck, uud)
    else:
        fcv = W1[WS_FC * _S + b]
    xdd = (fx + fcv) * im
    ydd = plz * im - G
    if keep:
        W1[WS_DUDD * _S + b] = xdd
        W1[WS_DZDD * _S + b] = ydd
    W1[WS_PLZ * _S + b] = plz
    W1[WS_PTZ * _S + b] = 0.0
    return xdd, ydd


@njit(cache=True, nogil=True, inline="always")
def _flat_rk4(a, W1, wgt, cn, xdd, ydd):
    """_rk4_walkers for slot a of a flat view, with the accelerations just evaluated."""
    uud = W1[WS_SUD * _S + a]
    zzd = W1[WS_SZD * _S + a]
    W1[WS_U1 * _S + a] += wgt * uud
    W1[WS_Z1 * _S + a] += wgt * zzd
    W1[WS_UD1 * _S + a] += wgt * xdd
    W1[WS_ZD1 * _S + a] += wgt * ydd
    W1[WS_SU * _S + a] = W1[WS_U * _S + a] + cn * uud
    W1[WS_SZ * _S + a] = W1[WS_Z * _S + a] + cn * zzd
    W1[WS_SUD * _S + a] = W1[WS_UD * _S + a] + cn * xdd
    W1[WS_SZD * _S + a] = W1[WS_ZD * _S + a] + cn * ydd


@njit(cache=True, nogil=True, inline="always")
def _evaluate_flat(stage, stats_pending, h, nv, nd, cont, upd, flat_views, WV, DV):
    """:func:`_evaluate_crowd` and, after stages 2-4 (upd), :func:`_rk4_walkers` in one pass
    over the slots per support range: crowds of up to _S walkers with 3 modes (the default).

    Those loops read and write about 30 rows. Over row views LLVM would guard them with
    hundreds of runtime alias checks, above its limit of 128, and not vectorise them
    (the reason _evaluate_crowd writes few rows per loop). Through flat views whose row
    stride is the compile-time constant _S, larger than any trip count, it proves the
    rows independent without checks. The stance-leg loop runs from 0 over views that start
    at nd (made once per call of _steps): a loop starting at a runtime offset was not
    vectorised ("unsafe indirect dependence"). The arithmetic is _evaluate_crowd's; the
    legs' contracted products are placed by LLVM from their operands' definitions, so that
    with the deck's deflection in registers instead of loaded from a row some fused
    multiply-adds fall on the other product: results differ in the last bits."""
    W1, P1, T1, W1s, P1s = flat_views
    SY = DV[DK_SY]
    SV = DV[DK_SV]
    y0 = SY[0]
    v0 = SV[0]
    y1 = SY[1]
    v1 = SV[1]
    y2 = SY[2]
    v2 = SV[2]
    wgt = h / 3.0 if stage < STAGE_4 else h / 6.0
    cn = 0.5 * h if stage == STAGE_2 else h
    m_d = min(nd, _S)
    ns = min(min(nv, _S) - max(m_d, 0), _S)
    # (the deck under the feet and the accelerations are stored where something reads them:
    # not at stages 2-4)
    if upd:
        for a in range(m_d):
            xdd, ydd = _flat_double(a, cont, False, W1, P1, T1, y0, v0, y1, v1, y2, v2)
            _flat_rk4(a, W1, wgt, cn, xdd, ydd)
        for j in range(ns):
            xdd, ydd = _flat_single(j, cont, False, W1s, P1s, y0, v0, y1, v1, y2, v2)
            _flat_rk4(j, W1s, wgt, cn, xdd, ydd)
    else:
        for a in range(m_d):
            _flat_double(a, cont, True, W1, P1, T1, y0, v0, y1, v1, y2, v2)
        for j in range(ns):
            _flat_single(j, cont, True, W1s, P1s, y0, v0, y1, v1, y2, v2)
    _evaluate_ends(stage, stats_pending, nv, nd, cont, WV)


@njit(cache=True, nogil=True, inline="always")
def _evaluate(stage, stats_pending, h, n, nv, nd, cont, rk4, rep, flat, flat_views, WS, WV, DK, DV, deck, Yb, Vb,
              PL, PT):
    """Evaluation of the whole system at the stage rows (walkers' SU..SZD, deck's SY, SV):
    the deck under every foot, both legs of every walker (branch-free, ds = 1 in double
    support; a crowd's single-support slots from nd on take the stance leg alone, see
    :func:`_evaluate_crowd`), its accelerations and leg loads; the modal loads and the deck's
    accelerations; RK4's end-state accumulation and next stage of the modes (stages 2-4);
    at the ends of an interval also the leg lengths, spring energy and continuous control
    force. The deck's stage accelerations are kept for the per-walker repair."""
    om, xi, Mm, tab = deck
    nm = om.shape[0]
    eu = WV[WS_SU]
    ez = WV[WS_SZ]
    eud = WV[WS_SUD]
    ezd = WV[WS_SZD]
    dudd = WV[WS_DUDD]
    dzdd = WV[WS_DZDD]
    plz_ = WV[WS_PLZ]
    ptz_ = WV[WS_PTZ]
    ll_ = WV[WS_LL]
    lt_ = WV[WS_LT]
    espr_ = WV[WS_ESPR]
    fce_ = WV[WS_FCE]
    im_ = WV[WS_IM]
    k_ = WV[WS_K]
    l0_ = WV[WS_L0]
    c_ = WV[WS_C]
    xl_ = WV[WS_XL]
    xt_ = WV[WS_XT]
    ds_ = WV[WS_DS]
    ltd_ = WV[WS_LTD]
    iden_ = WV[WS_IDEN]
    fc_ = WV[WS_FC]
    SY = DV[DK_SY]
    SV = DV[DK_SV]
    Y1 = DV[DK_Y1]
    V1 = DV[DK_V1]
    DA = DV[DK_DA]
    Q = DV[DK_Q]
    if flat:
        # (the walkers' RK4 update of stages 2-4 included: _steps skips _rk4_walkers)
        _evaluate_flat(stage, stats_pending, h, nv, nd, cont, rk4 and stage >= STAGE_2 and stage <= STAGE_4,
                       flat_views, WV, DV)
        _slot_loads(Q, plz_, ptz_, PL, PT, nm, n)
    elif n >= _NVEC:
        _evaluate_crowd(stage, stats_pending, n, nv, nd, cont, WV, DV, PL, PT, nm)
    else:
        # (Q is zero here: the loop over the modes below resets it)
        for a in range(n):
            wl = 0.0
            wdl = 0.0
            wt = 0.0
            wdt = 0.0
            for i in range(nm):
                p = PL[i, a]
                q = PT[i, a]
                wl += p * SY[i]
                wdl += p * SV[i]
                wt += q * SY[i]
                wdt += q * SV[i]
            fx, fz, plz, ptz, L, Lt, pdiss, pdeck, espr = _legs(
                eu[a], ez[a], eud[a], ezd[a], xl_[a], wl, wdl, xt_[a], wt, wdt,
                k_[a], l0_[a], c_[a], ds_[a], ltd_[a], iden_[a])
            if cont:
                fcv = _f_continuous(pdiss, pdeck, eud[a])
            else:
                fcv = fc_[a]
            dudd[a] = (fx + fcv) * im_[a]
            dzdd[a] = fz * im_[a] - G
            plz_[a] = plz
            ptz_[a] = ptz
            ll_[a] = L
            lt_[a] = Lt
            espr_[a] = espr
            fce_[a] = fcv
            for i in range(nm):
                Q[i] -= plz * PL[i, a] + ptz * PT[i, a]
    # deck accelerations, in one loop over the modes with their RK4 update after
    # stages 1-3 (few loops over the modes: with three modes each loop's set-up
    # costs as much as its work); Q is reset for the next evaluation
    upd = rk4 and stage >= STAGE_2 and stage <= STAGE_4
    wgt = h / 3.0 if stage < STAGE_4 else h / 6.0
    cn = 0.5 * h if stage == STAGE_2 else h
    for i in range(nm):
        da = Q[i] / Mm[i] - 2.0 * xi[i] * om[i] * SV[i] - om[i] * om[i] * SY[i]
        Q[i] = 0.0
        DA[i] = da
        if upd:
            vs = SV[i]
            Y1[i] += wgt * vs
            V1[i] += wgt * da
            SY[i] = Yb[i] + cn * vs
            SV[i] = Vb[i] + cn * da
    if rep:
        # the stage's deck accelerations, for the repair of a walker's events
        for i in range(nm):
            DK[DK_STAGE_A + stage, i] = DA[i]


@njit(cache=True, nogil=True, inline="always")
def _first_stage(nv, WV, DV, nm):
    """The evaluation at the interval's start (or the end of a whole interval, for the
    next one) becomes the first stage."""
    kudd = WV[WS_K1U]
    kzdd = WV[WS_K1Z]
    dudd = WV[WS_DUDD]
    dzdd = WV[WS_DZDD]
    A0 = DV[DK_A0]
    DA = DV[DK_DA]
    for a in range(nv):
        kudd[a] = dudd[a]
        kzdd[a] = dzdd[a]
    for i in range(nm):
        A0[i] = DA[i]


@njit(cache=True, nogil=True, inline="always")
def _rk4_walkers(stage, h, nv, WS, WV):
    """RK4 after stages 2-4: the walkers' end-state accumulation and next stage state."""
    su = WV[WS_U]
    sz = WV[WS_Z]
    sud = WV[WS_UD]
    szd = WV[WS_ZD]
    eu = WV[WS_SU]
    ez = WV[WS_SZ]
    eud = WV[WS_SUD]
    ezd = WV[WS_SZD]
    u1 = WV[WS_U1]
    z1 = WV[WS_Z1]
    ud1 = WV[WS_UD1]
    zd1 = WV[WS_ZD1]
    dudd = WV[WS_DUDD]
    dzdd = WV[WS_DZDD]
    wgt = h / 3.0 if stage < STAGE_4 else h / 6.0
    cn = 0.5 * h if stage == STAGE_2 else h
    for a in range(nv):
        u1[a] += wgt * eud[a]
        z1[a] += wgt * ezd[a]
        ud1[a] += wgt * dudd[a]
        zd1[a] += wgt * dzdd[a]
    for a in range(nv):
        ku = eud[a]
        kz = ezd[a]
        eu[a] = su[a] + cn * ku
        ez[a] = sz[a] + cn * kz
        eud[a] = sud[a] + cn * dudd[a]
        ezd[a] = szd[a] + cn * dzdd[a]


@njit(cache=True, nogil=True, inline="always")
def _walker_rk4(h, cont, fch, k1u, WS, DV, deck, Yb, Vb, PL, PT):
    """One walker (slot 0), RK4, a whole interval whose first stage is known: the stages
    2-4 and the evaluation at the end in one block, the walker's state kept in registers
    (the stage loop of _steps passes it through the rows of WS at every stage). The
    arithmetic is that of _interval_start, the scalar branch of _evaluate and
    _rk4_walkers, operation for operation (bitwise the same results: the walker path is
    compiled strictly), but that in single support the stance leg is evaluated alone
    (:func:`_stance_leg`: the same values, the trailing leg's terms being exact zeros
    there; its length only at the end evaluation). The start state is in the rows of WS but for the held control
    force fch and the first stage's u'' k1u (given: _walker_steps takes them before the
    grid point writes them); the modes' rows are left as the stage loop leaves them.
    Returns the end state (u, z, u', z'), its accelerations, the legs' vertical forces and
    lengths, the spring energy and the control force of the end evaluation."""
    om, xi, Mm, tab = deck
    nm = om.shape[0]
    A0 = DV[DK_A0]
    SY = DV[DK_SY]
    SV = DV[DK_SV]
    Y1 = DV[DK_Y1]
    V1 = DV[DK_V1]
    DA = DV[DK_DA]
    su = WS[WS_U, 0]
    sz = WS[WS_Z, 0]
    sud = WS[WS_UD, 0]
    szd = WS[WS_ZD, 0]
    k1z = WS[WS_K1Z, 0]
    xl = WS[WS_XL, 0]
    xt = WS[WS_XT, 0]
    k = WS[WS_K, 0]
    l0 = WS[WS_L0, 0]
    c = WS[WS_C, 0]
    ds = WS[WS_DS, 0]
    ltd = WS[WS_LTD, 0]
    iden = WS[WS_IDEN, 0]
    im = WS[WS_IM, 0]
    wgt = h / 6.0
    cn = 0.5 * h
    u1 = su + wgt * sud
    z1 = sz + wgt * szd
    ud1 = sud + wgt * k1u
    zd1 = szd + wgt * k1z
    eu = su + cn * sud
    ez = sz + cn * szd
    eud = sud + cn * k1u
    ezd = szd + cn * k1z
    # the deck under the feet is summed where the stage's deck state is made (in registers,
    # in the same order as the stage loop sums it from the rows)
    wl = 0.0
    wdl = 0.0
    wt = 0.0
    wdt = 0.0
    for i in range(nm):
        Y1[i] = Yb[i] + wgt * Vb[i]
        V1[i] = Vb[i] + wgt * A0[i]
        sy = Yb[i] + cn * Vb[i]
        sv = Vb[i] + cn * A0[i]
        SY[i] = sy
        SV[i] = sv
        p = PL[i, 0]
        q = PT[i, 0]
        wl += p * sy
        wdl += p * sv
        wt += q * sy
        wdt += q * sv
    dudd = 0.0
    dzdd = 0.0
    plz = 0.0
    ptz = 0.0
    L = 0.0
    Lt = 0.0
    espr = 0.0
    fcv = 0.0
    for stage in range(STAGE_2, STAGE_END + 1):
        if ds == 0.0:
            # single support: the stance leg alone (the values of _legs with ds = 0 but for
            # the signs of zeros: its trailing-leg terms are exact zeros there), one square
            # root and one division fewer per evaluation; the trailing leg's length, which
            # the rows keep, at the end evaluation only
            fx, plz, L, pdiss, pdeck, espr = _stance_leg(eu, ez, eud, ezd, xl, wl, wdl, k, l0, c)
            fz = plz
            ptz = 0.0
            if stage == STAGE_END:
                Lt = _leg_length(eu, ez, xt, wt)
        else:
            fx, fz, plz, ptz, L, Lt, pdiss, pdeck, espr = _legs(eu, ez, eud, ezd, xl, wl, wdl, xt, wt, wdt, k, l0,
                                                                c, ds, ltd, iden)
        if cont:
            fcv = _f_continuous(pdiss, pdeck, eud)
        else:
            fcv = fch
        dudd = (fx + fcv) * im
        dzdd = fz * im - G
        if stage == STAGE_END:
            for i in range(nm):
                qi = 0.0 - (plz * PL[i, 0] + ptz * PT[i, 0])
                DA[i] = qi / Mm[i] - 2.0 * xi[i] * om[i] * SV[i] - om[i] * om[i] * SY[i]
            break
        wgt = h / 3.0 if stage < STAGE_4 else h / 6.0
        cn = 0.5 * h if stage == STAGE_2 else h
        wl = 0.0
        wdl = 0.0
        wt = 0.0
        wdt = 0.0
        for i in range(nm):
            qi = 0.0 - (plz * PL[i, 0] + ptz * PT[i, 0])
            vs = SV[i]
            da = qi / Mm[i] - 2.0 * xi[i] * om[i] * vs - om[i] * om[i] * SY[i]
            y1 = Y1[i] + wgt * vs
            v1 = V1[i] + wgt * da
            Y1[i] = y1
            V1[i] = v1
            if stage == STAGE_4:
                # the end evaluation's state
                sy = y1
                sv = v1
            else:
                sy = Yb[i] + cn * vs
                sv = Vb[i] + cn * da
            SY[i] = sy
            SV[i] = sv
            p = PL[i, 0]
            q = PT[i, 0]
            wl += p * sy
            wdl += p * sv
            wt += q * sy
            wdt += q * sv
        u1 += wgt * eud
        z1 += wgt * ezd
        ud1 += wgt * dudd
        zd1 += wgt * dzdd
        if stage == STAGE_4:
            eu = u1
            ez = z1
            eud = ud1
            ezd = zd1
        else:
            eu = su + cn * eud
            ez = sz + cn * ezd
            eud = sud + cn * dudd
            ezd = szd + cn * dzdd
    return u1, z1, ud1, zd1, dudd, dzdd, plz, ptz, L, Lt, espr, fcv


@njit(cache=True, nogil=True, inline="always")
def _newmark_iterate(n, WS, WV, DK, DV, nm):
    """One modified Newton-Raphson update of the Newmark end accelerations (the walkers'
    2x2 blocks and the modes' diagonal frozen at the step's start); returns the largest
    correction."""
    dudd = WV[WS_DUDD]
    dzdd = WV[WS_DZDD]
    ap0 = WV[WS_NMA_U]
    ap1 = WV[WS_NMA_Z]
    si0 = WV[WS_NMI00]
    si1 = WV[WS_NMI01]
    si2 = WV[WS_NMI10]
    si3 = WV[WS_NMI11]
    ab = DV[DK_NMA]
    sb = DV[DK_NMS]
    DA = DV[DK_DA]
    dmax = 0.0
    for a in range(n):
        r1 = ap0[a] - dudd[a]
        r2 = ap1[a] - dzdd[a]
        d1 = -(si0[a] * r1 + si1[a] * r2)
        d2 = -(si2[a] * r1 + si3[a] * r2)
        ap0[a] += d1
        ap1[a] += d2
        dmax = max(dmax, abs(d1), abs(d2))
    for i in range(nm):
        d = -(ab[i] - DA[i]) / sb[i]
        ab[i] += d
        dmax = max(dmax, abs(d))
    return dmax


@njit(cache=True, nogil=True, inline="always")
def _newmark_state(h, n, WV, DV, Yb, Vb, nm, into_stage):
    """The state at the end of a Newmark interval (average acceleration: gamma 1/2,
    beta 1/4) from the accelerations in rows WS_NMA_U, WS_NMA_Z and DK_NMA: into the stage
    rows to be evaluated while iterating (into_stage), or as the interval's end state once
    converged."""
    su = WV[WS_U]
    sz = WV[WS_Z]
    sud = WV[WS_UD]
    szd = WV[WS_ZD]
    kudd = WV[WS_K1U]
    kzdd = WV[WS_K1Z]
    ap0 = WV[WS_NMA_U]
    ap1 = WV[WS_NMA_Z]
    A0 = DV[DK_A0]
    ab = DV[DK_NMA]
    if into_stage:
        u1, z1, ud1, zd1 = WV[WS_SU], WV[WS_SZ], WV[WS_SUD], WV[WS_SZD]
        Y1, V1 = DV[DK_SY], DV[DK_SV]
    else:
        u1, z1, ud1, zd1 = WV[WS_U1], WV[WS_Z1], WV[WS_UD1], WV[WS_ZD1]
        Y1, V1 = DV[DK_Y1], DV[DK_V1]
    hh = 0.25 * h * h
    for a in range(n):
        u1[a] = su[a] + h * sud[a] + hh * (kudd[a] + ap0[a])
        z1[a] = sz[a] + h * szd[a] + hh * (kzdd[a] + ap1[a])
        ud1[a] = sud[a] + 0.5 * h * (kudd[a] + ap0[a])
        zd1[a] = szd[a] + 0.5 * h * (kzdd[a] + ap1[a])
    for i in range(nm):
        Y1[i] = Yb[i] + h * Vb[i] + hh * (A0[i] + ab[i])
        V1[i] = Vb[i] + 0.5 * h * (A0[i] + ab[i])


@njit(cache=True, nogil=True, inline="always")
def _deck_top(Y, phihi, philo, nm):
    """An upper bound of the deck's deflection w over the span from the modal displacements
    Y: each mode's largest contribution, Y_i times the largest (phihi, >= 0) or the smallest
    (philo, <= 0) value of its shape by the sign of Y_i, summed; padded by 1e-12 of the bound
    of |w| for the rounding of w's evaluation. A swing-leg tip higher than this cannot touch
    the deck. (Sharper than the bound of |w| when the crowd's weight sags the deck: the first
    mode's shape is >= 0, so its sag lowers the bound instead of raising it.)"""
    b = 0.0
    r = 0.0
    for i in range(nm):
        y = Y[i]
        hi = phihi[i]
        lo = philo[i]
        b += y * (hi if y >= 0.0 else lo)
        r += abs(y) * max(hi, -lo)
    return b + r * 1e-12 + 1e-300


@njit(cache=True, nogil=True, inline="always")
def _screen_events(tt, h, n, gait_mode, rep, cont, WS, WV, DK, DV, deck, kind, span, Yb, Vb, PL, PT, PD, PI, act,
                   EVLOG, C, wk, wkb, PF):
    """Events inside an interval [tt, tt + h]: every walker's event function (touch-down
    only while descending at the end), the instants from the quintic Hermite interpolant
    of the interval. In repair mode each walker with an event is integrated again alone
    through it (its deck corrections summed in DK_C*); else the earliest event is kept.
    Returns (walker slot of the earliest event or -1, its kind, fraction, slope, walkers
    repaired, fraction of a gait-mode stop or -1)."""
    om, xi, Mm, tab = deck
    nm = om.shape[0]
    A0 = DV[DK_A0]
    Y1 = DV[DK_Y1]
    V1 = DV[DK_V1]
    DA = DV[DK_DA]
    scratch = DV[DK_SCRATCH]
    bnd1 = _deck_top(Y1, DV[DK_PHIHI], DK[DK_PHILO], nm)
    bnd0 = _deck_top(Yb, DV[DK_PHIHI], DK[DK_PHILO], nm)
    best = 2.0
    a_b = -1
    ev_b = -1
    gp_b = 0.0
    nrep = 0
    th_stop = -1.0
    # a first pass over the walkers (vectorised) flags those whose event function can
    # have crossed: the negations of _screen_walker's first tests, so that the full
    # screen runs for the few walkers near an event only (bitwise what screening every
    # walker gives: the same arithmetic, and the repairs change no other walker's flag)
    flag = WS[WS_FLAG]
    pre = n >= _NVEC and not gait_mode
    if pre:
        ds_ = WV[WS_DS]
        z1_ = WV[WS_Z1]
        zd1_ = WV[WS_ZD1]
        lt1_ = WV[WS_LT]
        l0_ = WV[WS_L0]
        sn_ = WV[WS_SIN]
        for a in range(n):
            l0 = l0_[a]
            quiet_single = (zd1_[a] >= 0.0) | (_tip_height(z1_[a], l0, sn_[a]) > bnd1)
            quiet_double = l0 - lt1_[a] > 0.0
            quiet = quiet_single if ds_[a] == 0.0 else quiet_double
            flag[a] = 0.0 if quiet else 1.0
    for a in range(n):
        if pre and flag[a] == 0.0:
            continue
        # (in repair mode the deck's corrections can leave an event function a
        # rounding-level step below zero at the start: an event there)
        ev, th, gp = _screen_walker(a, gait_mode, rep, h, WS, PD, act,
                                    (WS[WS_U, a], WS[WS_Z, a], WS[WS_UD, a], WS[WS_ZD, a], WS[WS_K1U, a],
                                     WS[WS_K1Z, a]),
                                    (WS[WS_U1, a], WS[WS_Z1, a], WS[WS_UD1, a], WS[WS_ZD1, a], WS[WS_DUDD, a],
                                     WS[WS_DZDD, a], WS[WS_LT, a]),
                                    (Yb, Vb, A0, Y1, V1, DA), bnd0, bnd1, wk, nm, kind, tab, span, PT)
        if ev < 0:
            continue
        if rep:
            # this walker alone through its events; the deck corrected below
            if nrep == 0:
                for i in range(nm):
                    DK[DK_CY, i] = 0.0
                    DK[DK_CV, i] = 0.0
                    DK[DK_CA, i] = 0.0
            nrep += 1
            th_stop = _repair(a, (ev, th, gp), tt, h, cont, gait_mode, WS, PL, PT, DK, PF, wk, act, (PD, PI),
                              EVLOG, C, deck, nm, kind, span, (Yb, Vb, A0, Y1, V1, DA), scratch)
            if th_stop >= 0.0:
                break
            continue
        if th < best:
            best = th
            a_b = a
            ev_b = ev
            gp_b = gp
            for q in range(NWK):
                wkb[q] = wk[q]
    return a_b, ev_b, best, gp_b, nrep, th_stop


@njit(cache=True, nogil=True, inline="always")
def _take_interval(nv, WV, DV, Yb, Vb, nm, with_derivatives):
    """The interval's end state becomes the start of what follows (with the end
    derivatives as the next first stage when the interval was a whole one)."""
    _copy_state(_walker_state(WV, WS_U1), _walker_state(WV, WS_U), nv, DV[DK_Y1], DV[DK_V1], Yb, Vb, nm)
    if with_derivatives:
        _first_stage(nv, WV, DV, nm)


@njit(cache=True, nogil=True, inline="always")
def _end_of_step(n, need_eval, gait_mode, span, WS, WV, DK, DV, deck, kind, Yb, PL, PD, act, flat_rows, W1):
    """After a grid step: every walker's control work over it (the held force times its
    horizontal travel), then whether it stumbled (:func:`_stumble_reason`) or has left the
    deck (its COM and every foot in contact past the far end), marked in row WS_REMOVE.
    Returns the number of walkers marked. A crowd with rows of the fixed length _S
    (flat_rows) takes its first pass over the flat view W1 (:func:`_end_walkers_flat`)."""
    om, xi, Mm, tab = deck
    nm = om.shape[0]
    su = WV[WS_U]
    sz = WV[WS_Z]
    sud = WV[WS_UD]
    szd = WV[WS_ZD]
    fc_ = WV[WS_FC]
    ugrid_ = WV[WS_UGRID]
    awc_ = WV[WS_WCTRL]
    awcd_ = WV[WS_WCTRL_DECK]
    rm_ = WV[WS_REMOVE]
    # a crowd's first pass (vectorised): the control work, and clearing the walkers that
    # plainly walk on (:func:`_walks_on`); the rest take the full checks below (exact:
    # what those checks give for a cleared walker), none when every walker was cleared
    flag = WS[WS_FLAG]
    quick = n >= _NVEC and not need_eval and not gait_mode
    if quick:
        top = _deck_top(Yb, DV[DK_PHIHI], DK[DK_PHILO], nm)
        if flat_rows:
            n_flag = _end_walkers_flat(n, span, top, W1)
        else:
            ds_ = WV[WS_DS]
            l0_ = WV[WS_L0]
            sn_ = WV[WS_SIN]
            ll_ = WV[WS_LL]
            xl_ = WV[WS_XL]
            xt_ = WV[WS_XT]
            for a in range(n):
                awc_[a], awcd_[a] = _control_work(fc_[a], su[a], ugrid_[a], span, awc_[a], awcd_[a])
            n_flag = 0
            for a in range(n):
                clear = _walks_on(sz[a], sud[a], szd[a], l0_[a], sn_[a], ll_[a], ds_[a] == 0.0, xl_[a], xt_[a], su[a],
                                  span, top)
                flag[a] = 0.0 if clear else 1.0
                rm_[a] = 0.0
                n_flag += 0 if clear else 1
        if n_flag == 0:
            return 0
    n_rm = 0
    for a in range(n):
        if quick:
            if flag[a] == 0.0:
                continue
        else:
            awc_[a], awcd_[a] = _control_work(fc_[a], su[a], ugrid_[a], span, awc_[a], awcd_[a])
        j = act[a]
        l0 = WS[WS_L0, a]
        single = WS[WS_DS, a] == 0.0
        reason = R_NONE
        if sz[a] >= 0.5 * l0 and sud[a] > 0.0:
            Ls = _leg_length(su[a], sz[a], WS[WS_XL, a], _modal_sum(PL, a, Yb, nm)) if need_eval else WS[WS_LL, a]
            below = False
            if single and Ls < l0 and (not gait_mode or PD[A_NTD, j] < 1.0) and szd[a] < 0.0:
                hz = _tip_height(sz[a], l0, WS[WS_SIN, a])
                if hz <= _deck_top(Yb, DV[DK_PHIHI], DK[DK_PHILO], nm):
                    # descending with the swing-leg tip already below the deck: the apex
                    # stayed below the touch-down height
                    below = _tip_gap(sz[a], l0, WS[WS_SIN, a],
                                     _w_at(_tip_x(su[a], l0, WS[WS_COS, a]), Yb, nm, kind, tab, span)) <= 0.0
            reason = _stumble_reason(sz[a], sud[a], szd[a], l0, Ls, single, below)
        else:
            reason = _stumble_reason(sz[a], sud[a], szd[a], l0, 0.0, single, False)
        if reason != R_NONE:
            rm_[a] = 1.0 + reason
            n_rm += 1
            continue
        xmin = WS[WS_XL, a]
        if not single:
            xmin = min(xmin, WS[WS_XT, a])
        if su[a] > span and xmin > span:
            rm_[a] = -1.0
            n_rm += 1
        else:
            rm_[a] = 0.0
    return n_rm


@njit(cache=True, nogil=True, inline="always")
def _end_walkers_flat(n, span, top, W1):
    """The first pass of :func:`_end_of_step` for a crowd with rows of the fixed length _S,
    in one loop over the flat view W1 (as :func:`_grid_walkers_flat`): the control work,
    the flag of each walker not plainly walking on, zero in row WS_REMOVE. Returns the
    number flagged."""
    n_flag = 0
    for a in range(n):
        u = W1[WS_U * _S + a]
        W1[WS_WCTRL * _S + a], W1[WS_WCTRL_DECK * _S + a] = _control_work(
            W1[WS_FC * _S + a], u, W1[WS_UGRID * _S + a], span, W1[WS_WCTRL * _S + a], W1[WS_WCTRL_DECK * _S + a])
        clear = _walks_on(W1[WS_Z * _S + a], W1[WS_UD * _S + a], W1[WS_ZD * _S + a], W1[WS_L0 * _S + a],
                          W1[WS_SIN * _S + a], W1[WS_LL * _S + a], W1[WS_DS * _S + a] == 0.0, W1[WS_XL * _S + a],
                          W1[WS_XT * _S + a], u, span, top)
        W1[WS_FLAG * _S + a] = 0.0 if clear else 1.0
        W1[WS_REMOVE * _S + a] = 0.0
        n_flag += 0 if clear else 1
    return n_flag


@njit(cache=True, nogil=True, inline="always")
def _rows(A):
    """The 54 rows of a work array (WS, DK) as a tuple of views, made once per _steps call
    so that the time loop's blocks index a loop-invariant tuple instead of slicing their
    rows anew in every step."""
    return (A[0], A[1], A[2], A[3], A[4], A[5], A[6], A[7], A[8], A[9], A[10], A[11], A[12], A[13],
            A[14], A[15], A[16], A[17], A[18], A[19], A[20], A[21], A[22], A[23], A[24],
            A[25], A[26], A[27], A[28], A[29], A[30], A[31], A[32], A[33], A[34], A[35],
            A[36], A[37], A[38], A[39], A[40], A[41], A[42], A[43], A[44], A[45], A[46],
            A[47], A[48], A[49], A[50], A[51], A[52], A[53])


@njit(cache=True, nogil=True, error_model="numpy", fastmath=_FM_WALKER)
def _walker_steps(opts, deck, kind, span, walkers, Yb, Vb, stats, rec, EVLOG, C, work, step, nxt):
    """The grid steps of one walker (RK4, its first stage known) that have no event, from
    ``step`` on: each taken as _steps takes it, operation for operation, in a function of
    its own (in the whole of _steps the same code ran about 11 % slower, its speed moving
    with changes elsewhere in _steps). The grid point's control force and first stage are
    made first in registers, the interval integrated (_walker_rk4) and screened; a step with
    an event is left untaken (only scratch rows written) to _steps, which takes it again
    from its start and handles the event; an event-free step is then written: the grid
    point (the walker's part of _grid_point, then _grid_stations, before the end of the
    interval overwrites the rows they read), the end state as the next start, the
    end-of-step checks. Returns the step
    reached: before an arrival is due or an event, at n_steps_max, or after a step that
    marked the walker to leave (their number in IS[IS_N_REMOVE])."""
    dt, n_steps_max, integ, ctrl, rec_every, rec_ped, gait_mode, n_repair = opts
    PD, PI = _unowned(walkers[0]), _unowned(walkers[1])
    phi_st, ST, ring = _unowned(stats[0]), _unowned(stats[1]), _unowned(stats[2])
    rec = (_unowned(rec[0]), _unowned(rec[1]), _unowned(rec[2]), _unowned(rec[3]), _unowned(rec[4]))
    deck = (_unowned(deck[0]), _unowned(deck[1]), _unowned(deck[2]), _unowned(deck[3]))
    WS, DK, PL, PT = _unowned(work[0]), _unowned(work[1]), _unowned(work[2]), _unowned(work[3])
    act, pos, wk, IS = _unowned(work[4]), _unowned(work[5]), _unowned(work[6]), _unowned(work[9])
    top = _unowned(work[10])
    WV, DV = _rows(WS), _rows(DK)
    Yb, Vb, EVLOG, C = _unowned(Yb), _unowned(Vb), _unowned(EVLOG), _unowned(C)
    tab = deck[3]
    nm = deck[0].shape[0]
    N = PD.shape[1]
    cont = ctrl == CTRL_CONTINUOUS
    paper = ctrl == CTRL_PAPER
    A0 = DV[DK_A0]
    Y1 = DV[DK_Y1]
    V1 = DV[DK_V1]
    DA = DV[DK_DA]
    phihi = DV[DK_PHIHI]
    philo = DK[DK_PHILO]
    t_arrive = PD[P_T_ARRIVE, nxt] if nxt < N else np.inf
    rec_phase = step % rec_every  # kept by counting: the grid point is recorded at 0
    while step < n_steps_max:
        t = step * dt
        if t_arrive <= t + 1e-12 * dt:
            break
        # the grid point's control force and corrected first stage, as _grid_point makes them
        su = WS[WS_U, 0]
        sz = WS[WS_Z, 0]
        sud = WS[WS_UD, 0]
        szd = WS[WS_ZD, 0]
        k1u = WS[WS_K1U, 0]
        fc = _held_force(paper, cont, dt, WS[WS_M, 0], sud, szd, sz, WS[WS_ESPR, 0], WS[WS_E0, 0], WS[WS_FCE, 0])
        if paper:
            k1u += (fc - WS[WS_FC, 0]) * WS[WS_IM, 0]
        u1, z1, ud1, zd1, dudd, dzdd, plz, ptz, L, Lt, espr, fcv = _walker_rk4(dt, cont, fc, k1u, WS, DV, deck, Yb,
                                                                                Vb, PL, PT)
        # the event screen of _screen_events (the deck's bounds serve the touch-down tests
        # only: taken when they can be reached)
        if WS[WS_DS, 0] == 0.0 and zd1 < 0.0:
            bnd1 = _deck_top(Y1, phihi, philo, nm)
            bnd0 = _deck_top(Yb, phihi, philo, nm)
        else:
            bnd1 = np.inf
            bnd0 = np.inf
        ev, th, gp = _screen_walker(0, gait_mode, False, dt, WS, PD, act, (su, sz, sud, szd, k1u, WS[WS_K1Z, 0]),
                                    (u1, z1, ud1, zd1, dudd, dzdd, Lt), (Yb, Vb, A0, Y1, V1, DA), bnd0, bnd1, wk,
                                    nm, kind, tab, span, PT)
        if ev >= 0:
            break
        # the grid point: the walker's part of _grid_point with the force and first stage made
        # above (the same values), then its stations, records and counters
        WS[WS_K1U, 0] = k1u
        WS[WS_FC, 0] = fc
        WS[WS_UGRID, 0] = su
        WS[WS_TDECK, 0], WS[WS_FSUM, 0], WS[WS_FMAX, 0], WS[WS_GRFMAX, 0] = _deck_statistics(
            (su >= 0.0) & (su <= span), fc, WS[WS_PLZ, 0] + WS[WS_PTZ, 0], dt, WS[WS_TDECK, 0], WS[WS_FSUM, 0],
            WS[WS_FMAX, 0], WS[WS_GRFMAX, 0])
        _grid_stations(rec_phase == 0, t, 1, span, WS, WV, deck, Yb, Vb, DV, phi_st, ST, ring, top, rec, rec_ped, PD,
                       PI, pos, C)
        # the end of the interval becomes the next start: the rows read at a grid point and by
        # the checks (the stage and end rows are scratch, written by _steps before it reads them)
        WS[WS_U, 0] = u1
        WS[WS_Z, 0] = z1
        WS[WS_UD, 0] = ud1
        WS[WS_ZD, 0] = zd1
        WS[WS_K1U, 0] = dudd
        WS[WS_K1Z, 0] = dzdd
        WS[WS_PLZ, 0] = plz
        WS[WS_PTZ, 0] = ptz
        WS[WS_LL, 0] = L
        WS[WS_LT, 0] = Lt
        WS[WS_ESPR, 0] = espr
        WS[WS_FCE, 0] = fcv
        for i in range(nm):
            Yb[i] = Y1[i]
            Vb[i] = V1[i]
            A0[i] = DA[i]
        step += 1
        rec_phase = rec_phase + 1 if rec_phase + 1 < rec_every else 0
        n_rm = _end_of_step(1, False, gait_mode, span, WS, WV, DK, DV, deck, kind, Yb, PL, PD, act, False, WV[0])
        if n_rm > 0:
            IS[IS_N_REMOVE] = n_rm
            break
    return step


@njit(cache=True, nogil=True, error_model="numpy", fastmath=_FM_WALKER)
def _steps(opts, deck, kind, span, walkers, Yb, Vb, stats, rec, EVLOG, C, work, n):
    """Grid steps of run() with a fixed set of n walkers on the deck (so the runtime alias checks of the
    vectorised loops over the walkers are made once per call). opts: (dt, n_steps_max, integrator, control law,
    record every, recorded walker, gait mode, repair from); deck: (omega, xi, modal masses, shape table); walkers:
    (PD, PI); stats: (shapes at the stations, ST, ring); rec: the records; work: (WS, DK, PL, PT, act, pos, wk,
    wkb, PF, IS, the stations' ring tops). Returns (to run) at an arrival, when walkers leave (row WS_REMOVE of
    WS), on a stop request or at the last step."""
    dt, n_steps_max, integ, ctrl, rec_every, rec_ped, gait_mode, n_repair = opts
    # every array through an unowned copy (no reference counting in the loop, see _unowned)
    PD, PI = _unowned(walkers[0]), _unowned(walkers[1])
    phi_st, ST, ring = _unowned(stats[0]), _unowned(stats[1]), _unowned(stats[2])
    rec = (_unowned(rec[0]), _unowned(rec[1]), _unowned(rec[2]), _unowned(rec[3]), _unowned(rec[4]))
    deck = (_unowned(deck[0]), _unowned(deck[1]), _unowned(deck[2]), _unowned(deck[3]))
    WS, DK, PL, PT = _unowned(work[0]), _unowned(work[1]), _unowned(work[2]), _unowned(work[3])
    act, pos, wk, wkb, PF, IS = (_unowned(work[4]), _unowned(work[5]), _unowned(work[6]), _unowned(work[7]),
                                 _unowned(work[8]), _unowned(work[9]))
    top = _unowned(work[10])
    WV, DV = _rows(WS), _rows(DK)
    Yb, Vb, EVLOG, C = _unowned(Yb), _unowned(Vb), _unowned(EVLOG), _unowned(C)
    nm = deck[0].shape[0]
    N = PD.shape[1]
    cont = ctrl == CTRL_CONTINUOUS
    paper = ctrl == CTRL_PAPER
    rk4 = integ == INT_RK4
    # events repaired walker by walker (RK4, crowds of n_repair walkers or more on the deck)
    rep = rk4 and n >= n_repair
    one_rk4 = rk4 and n == 1 and not rep
    diag = C.shape[0] > NC
    nv, nd = _slot_ranges(n, rep, WS, PL, PT, act, pos)
    # crowds of up to _S walkers: rows of the fixed length _S, the bookkeeping loops over
    # flat views (made once per call, unowned: reference counting in their loops would
    # stop the vectoriser); on a 3-mode deck the one-pass evaluation too
    flat_rows = n >= _NVEC and WS.shape[1] == _S
    flat = flat_rows and nm == 3
    W1 = _unowned(WS.reshape(WS.size))
    P1 = _unowned(PL.reshape(PL.size))
    c0 = max(min(nd, _S), 0)
    flat_views = (W1, P1, _unowned(PT.reshape(PT.size)), _unowned(W1[c0:]), _unowned(P1[c0:]))
    step = IS[IS_STEP]
    need_eval = IS[IS_NEED_EVAL] != 0
    nxt = IS[IS_NEXT]
    IS[IS_N_REMOVE] = 0
    resplit = False
    while step < n_steps_max:
        if one_rk4 and not need_eval:
            # one walker's steps without events (the first with an event is taken below)
            step = _walker_steps(opts, deck, kind, span, walkers, Yb, Vb, stats, rec, EVLOG, C, work, step, nxt)
            if IS[IS_N_REMOVE] > 0 or step >= n_steps_max:
                break
        t = step * dt
        if nxt < N and PD[P_T_ARRIVE, nxt] <= t + 1e-12 * dt:
            break
        # ---- one grid step [t, t + dt]: intervals between located events ----
        tt = t
        h_left = dt
        have_k1 = not need_eval
        stats_pending = True
        job = _J_FULL
        hc = dt
        h_int = dt
        th_b = 1.0
        gp_b = 0.0
        a_b = -1
        ev_b = -1
        npol = 0
        while True:
            if stats_pending and have_k1:
                _grid_point(step % rec_every == 0, t, dt, n, paper, cont, span, WS, WV, deck, Yb, Vb, DK, DV, phi_st,
                            ST, ring, top, rec, rec_ped, PD, PI, pos, C, flat_rows, W1)
                stats_pending = False
            # ---- integrate [tt, tt + h] from its start: RK4 stages or Newmark
            # iterations, then (for a whole interval) the derivatives at its end, which
            # are the next step's first stage ----
            h = h_left if job == _J_FULL else hc
            want_end = job == _J_FULL
            stage = STAGE_2 if have_k1 else STAGE_START
            need_init = have_k1
            need_trial = False
            it_nm = 0
            while True:
                if need_init:
                    need_init = False
                    _interval_start(rk4, h, n, nv, WS, WV, DK, DV, deck, Yb, Vb, PL, PT)
                    need_trial = not rk4
                if need_trial:
                    need_trial = False
                    _newmark_state(h, n, WV, DV, Yb, Vb, nm, True)
                _stage_state(stage, nv, WV, DV, Yb, Vb, nm)
                _evaluate(stage, stats_pending, h, n, nv, nd, cont, rk4, rep, flat, flat_views, WS, WV, DK, DV, deck,
                          Yb, Vb, PL, PT)
                if stage == STAGE_START:
                    _first_stage(nv, WV, DV, nm)
                    have_k1 = True
                    if stats_pending:
                        break
                    need_init = True
                    stage = STAGE_2
                    continue
                if stage == STAGE_END:
                    break
                if rk4:
                    if not flat:
                        _rk4_walkers(stage, h, nv, WS, WV)
                    if stage < STAGE_4:
                        stage += 1
                        continue
                else:
                    dmax = _newmark_iterate(n, WS, WV, DK, DV, nm)
                    if not (dmax < 1e-10 or it_nm == 99):
                        it_nm += 1
                        need_trial = True
                        continue
                    if not dmax < 1e-10:
                        C[C_NEWTON_FAIL] += 1
                    _newmark_state(h, n, WV, DV, Yb, Vb, nm, False)
                if want_end:
                    stage = STAGE_END
                    continue
                break
            if stats_pending:
                continue
            if job == _J_FULL:
                # ---- events inside the interval ----
                a_b, ev_b, best, gp_b, nrep, th_stop = _screen_events(
                    tt, h, n, gait_mode, rep, cont, WS, WV, DK, DV, deck, kind, span, Yb, Vb, PL, PT, PD, PI, act,
                    EVLOG, C, wk, wkb, PF)
                if th_stop >= 0.0:
                    # gait mode: the run stops at the walker's event
                    _take_interval(n, WV, DV, Yb, Vb, 0, False)
                    for i in range(nm):
                        Yb[i] = DK[DK_S1Y, i]
                        Vb[i] = DK[DK_S1V, i]
                    tt += th_stop * h
                    need_eval = True
                    break
                if nrep > 0:
                    for i in range(nm):
                        DK[DK_Y1, i] += DK[DK_CY, i]
                        DK[DK_V1, i] += DK[DK_CV, i]
                        DK[DK_DA, i] += DK[DK_CA, i]
                if a_b < 0:
                    # no event: accept the interval
                    _take_interval(nv, WV, DV, Yb, Vb, nm, True)
                    need_eval = False
                    if nrep > 0 and nd < nv and not _keep_split(nd, n, WS, PL, PT, act, pos):
                        # no single-support slot below nd left for a walker that touched
                        # down: back to run() after this step, which partitions again
                        resplit = True
                    break
                for i in range(nm):
                    DK[DK_YE, i] = DK[DK_Y1, i]
                    DK[DK_VE, i] = DK[DK_V1, i]
                    DK[DK_AE, i] = DK[DK_DA, i]
                h_int = h
                th_b = best
                hc = th_b * h_int
                npol = 0
                job = _J_SUB
                continue
            # ---- substep to the event instant: residual, Newton polish if needed ----
            a = a_b
            g_act = _g_state(ev_b, WS[WS_U1, a], WS[WS_Z1, a], WS[WS_L0, a], WS[WS_SIN, a], WS[WS_COS, a],
                             wkb[WK_XF], DK[DK_Y1], nm, kind, deck[3], span, PT, a)
            thn = _newton_polish(th_b, g_act, gp_b, npol)
            if thn >= 0.0:
                th_b = thn
                hc = th_b * h_int
                npol += 1
                if diag:
                    C[NC + 1] += 1
                continue
            if abs(g_act) > _EV_TOL:
                C[C_ROOT_FAIL] += 1
            if diag:
                C[NC] = max(C[NC], np.int64(min(abs(g_act), 1.0) * 1e18))
            _take_interval(nv, WV, DV, Yb, Vb, nm, False)
            tt += hc
            h_left -= hc
            C[C_EVENTS_LOCATED] += 1
            # ---- switch the contact of walker a_b at tt ----
            _switch(a_b, ev_b, tt, WS[WS_U, a_b], WS[WS_Z, a_b], WS, PL, PT, PD, PI, act, EVLOG, C, Yb, nm, kind,
                    deck[3], span, DK[DK_SCRATCH])
            if C[C_STOP] != 0 or h_left <= 1e-12 * dt:
                need_eval = True
                break
            have_k1 = False
            job = _J_FULL
        step += 1
        if C[C_STOP] != 0:
            break
        # ---- end-of-step checks: control work, stumbles, leaving the deck ----
        n_rm = _end_of_step(n, need_eval, gait_mode, span, WS, WV, DK, DV, deck, kind, Yb, PL, PD, act, flat_rows,
                            W1)
        if n_rm > 0:
            IS[IS_N_REMOVE] = n_rm
            break
        if resplit:
            break
    IS[IS_STEP] = step
    IS[IS_NEED_EVAL] = 1 if need_eval else 0


@njit(cache=True, nogil=True)
def _write_back(a, j, WS, PL, PT, X, PD, PI, PHI, nm):
    """Copy walker j's state, accumulators and foot shapes from deck slot a back to its own columns."""
    X[X_U, j] = WS[WS_U, a]
    X[X_Z, j] = WS[WS_Z, a]
    X[X_UD, j] = WS[WS_UD, a]
    X[X_ZD, j] = WS[WS_ZD, a]
    PD[W_FC, j] = WS[WS_FC, a]
    PD[A_TDECK, j] = WS[WS_TDECK, a]
    PD[A_FSUM, j] = WS[WS_FSUM, a]
    PD[A_FMAX, j] = WS[WS_FMAX, a]
    PD[A_GRF_MAX, j] = WS[WS_GRFMAX, a]
    PD[A_W_CTRL, j] = WS[WS_WCTRL, a]
    PD[A_W_CTRL_DECK, j] = WS[WS_WCTRL_DECK, a]
    lead = PI[I_LEAD, j]
    for i in range(nm):
        PHI[lead, i, j] = PL[i, a]
        PHI[1 - lead, i, j] = PT[i, a]


@njit(cache=True, nogil=True, error_model="numpy")
def run(opts, deck, kind, span, walkers, Yb, Vb, stats, rec, EVLOG, C):
    """Simulate walkers (sorted by arrival time) on the modal deck until all have left.

    Arrays are allocated by the caller; see the Python layer for their shapes.
    Returns the time reached. If C has more than NC entries, C[NC] receives the
    largest event residual |g| met (in 1e-18 m) and C[NC + 1] the number of Newton
    polish substeps (diagnostics).

    Layout: the walkers on the deck occupy slots 0..nact-1 of the rows of WS
    (structure of arrays; act maps slot -> walker, pos walker -> slot; a walker
    that leaves is swap-removed), so that the stage evaluation is a vectorisable
    loop. Each slot keeps its leading foot (always in contact) and trailing foot
    (in contact when ds = 1) with their mode-shape values cached at touch-down
    (PL, PT: mode i of slot a at [i, a]). The state PD/PI/X/PHI of the
    interface is kept up to date at events and written back when a walker leaves
    and at the end. Arrivals and departures are handled here, the grid steps in
    between by _steps.

    opts: (dt, n_steps_max, integrator, control law, record every, recorded walker,
    gait mode, repair from); deck: (omega, xi, modal masses, shape table); walkers:
    (PD, PI, PHI, X); stats: (shapes at the stations, ST, ring); rec: (REC_T, REC_ST,
    REC_YV, REC_N, REC_P).
    """
    dt, n_steps_max = opts[0], opts[1]
    gait_mode = opts[6]
    om, tab = deck[0], deck[3]
    PD, PI, PHI, X = walkers
    N = PD.shape[1]
    nm = om.shape[0]
    NW = ((max(N, 1) + 7) // 8) * 8  # slots, padded for the vectorised loops
    if N >= _NVEC and NW <= _S:
        NW = _S  # the fixed row length of _evaluate_flat
    nmp = max(nm, 1)
    act = np.zeros(NW, np.int64)
    pos = np.full(NW, -1, np.int64)
    # WS, PL and PT are the rows of one 64-byte aligned block: at the row length _S (4160
    # bytes, 64 more than a page) its 61 rows (3 modes) then start at 61 distinct offsets
    # modulo 4096, and no store to one row can be taken for a store to the address a load of
    # another reads (4K aliasing, which compares the low 12 address bits first). Allocated
    # apart, where the allocator put PL and PT against WS made a crowd's run 1.6x slower in
    # some processes than in others (100 walkers: 11-12 against 17-18e6 pedestrian-steps/s)
    nrow = NWS + 2 * nmp
    buf = np.zeros(nrow * NW + 8)
    o = ((64 - buf.ctypes.data % 64) % 64) // 8
    BLK = buf[o:o + nrow * NW].reshape((nrow, NW))
    WS = BLK[:NWS]
    PL = BLK[NWS:NWS + nmp]
    PT = BLK[NWS + nmp:]
    DK = np.zeros((NDK, nmp))
    wk = np.zeros(16)
    wkb = np.zeros(16)
    PF = np.zeros((2, 4))
    IS = np.zeros(NIS, np.int64)
    scratch = np.zeros(nmp)
    top = np.zeros(max(stats[1].shape[1], 1))  # the stations' ring sums whose running RMS was taken
    work = (WS, DK, PL, PT, act, pos, wk, wkb, PF, IS, top)
    # the shapes' ranges over the span: sin(i pi x / L) in [0, 1] for the first mode and
    # [-1, 1] for the others; a table's nodes (its linear interpolant stays within them),
    # widened to hold 0 (the ground off the span, w = 0, is bounded too)
    for i in range(nmp):
        DK[DK_PHIHI, i] = 1.0
        DK[DK_PHILO, i] = 0.0 if i == 0 else -1.0
    if kind != SHAPE_SINE:
        for i in range(nm):
            hi = 0.0
            lo = 0.0
            for q in range(tab.shape[1]):
                hi = max(hi, tab[i, q])
                lo = min(lo, tab[i, q])
            DK[DK_PHIHI, i] = hi
            DK[DK_PHILO, i] = lo
    nact = 0
    nxt = 0
    t = 0.0
    step = 0
    need_eval = True
    while step < n_steps_max:
        t = step * dt
        # arrivals
        while nxt < N and PD[P_T_ARRIVE, nxt] <= t + 1e-12 * dt:
            j = nxt
            a = nact
            x0 = PD[P_X0, j]
            WS[WS_U, a] = x0
            WS[WS_Z, a] = PD[P_Z0, j]
            WS[WS_UD, a] = PD[P_UD0, j]
            WS[WS_ZD, a] = 0.0
            X[X_U, j] = WS[WS_U, a]
            X[X_Z, j] = WS[WS_Z, a]
            X[X_UD, j] = WS[WS_UD, a]
            X[X_ZD, j] = 0.0
            PI[I_PHASE, j] = PH_SINGLE
            PI[I_LEAD, j] = 0
            PD[F_X0, j] = x0
            PD[F_X1, j] = x0
            PD[F_ON0, j] = 1.0
            PD[F_ON1, j] = 0.0
            PD[W_FC, j] = 0.0
            PD[A_T_START, j] = t
            WS[WS_M, a] = PD[P_MASS, j]
            WS[WS_IM, a] = 1.0 / PD[P_MASS, j]
            WS[WS_K, a] = PD[P_K, j]
            WS[WS_L0, a] = PD[P_L0, j]
            WS[WS_C, a] = PD[P_C, j]
            WS[WS_SIN, a] = PD[P_SIN, j]
            WS[WS_COS, a] = PD[P_COS, j]
            WS[WS_E0, a] = PD[P_E0, j]
            WS[WS_XL, a] = x0
            WS[WS_XT, a] = x0
            WS[WS_DS, a] = 0.0
            WS[WS_LTD, a] = 0.0
            WS[WS_IDEN, a] = 0.0
            WS[WS_FC, a] = 0.0
            WS[WS_TDECK, a] = PD[A_TDECK, j]
            WS[WS_FSUM, a] = PD[A_FSUM, j]
            WS[WS_FMAX, a] = PD[A_FMAX, j]
            WS[WS_GRFMAX, a] = PD[A_GRF_MAX, j]
            WS[WS_WCTRL, a] = PD[A_W_CTRL, j]
            WS[WS_WCTRL_DECK, a] = PD[A_W_CTRL_DECK, j]
            shapes_at(x0, nm, kind, tab, span, scratch)
            for i in range(nm):
                PL[i, a] = scratch[i]
                PT[i, a] = 0.0
                PHI[LEG_0, i, j] = scratch[i]
                PHI[LEG_1, i, j] = 0.0
            act[a] = j
            pos[j] = a
            _log_event(EVLOG, C, t, j, EV_START, x0, 0)
            nact += 1
            nxt += 1
            need_eval = True
        if nact == 0 and nxt >= N:
            break
        IS[IS_STEP] = step
        IS[IS_NEED_EVAL] = 1 if need_eval else 0
        IS[IS_NEXT] = nxt
        _steps(opts, deck, kind, span, (PD, PI), Yb, Vb, stats, rec, EVLOG, C, work, nact)
        step = IS[IS_STEP]
        need_eval = IS[IS_NEED_EVAL] != 0
        t = step * dt
        if IS[IS_N_REMOVE] > 0:
            # walkers leaving at this grid point, in slot order with swap-removal
            a = 0
            while a < nact:
                mark = WS[WS_REMOVE, a]
                if mark == 0.0:
                    a += 1
                    continue
                j = act[a]
                reason = R_NONE if mark < 0.0 else int(mark) - 1
                # write the walker back, then swap-remove its slot
                _write_back(a, j, WS, PL, PT, X, PD, PI, PHI, nm)
                PI[I_PHASE, j] = PH_STUMBLED if reason != R_NONE else PH_DONE
                PI[I_REASON, j] = reason
                PD[A_T_END, j] = t
                PD[A_X_END, j] = WS[WS_U, a]
                _log_event(EVLOG, C, t, j, EV_STUMBLE if reason != R_NONE else EV_DONE, WS[WS_U, a], reason)
                b = nact - 1
                if a != b:
                    WS[WS_REMOVE, a] = WS[WS_REMOVE, b]
                    jb = act[b]
                    act[a] = jb
                    pos[jb] = a
                    for r in WS_CARRIED:
                        WS[r, a] = WS[r, b]
                    for i in range(nm):
                        PL[i, a] = PL[i, b]
                        PT[i, a] = PT[i, b]
                pos[j] = -1
                nact -= 1
                need_eval = True
                if gait_mode:
                    C[C_STOP] = 2
        if C[C_STOP] != 0:
            break
    # write back the walkers still on the deck; they ran out of time
    for a in range(nact):
        j = act[a]
        _write_back(a, j, WS, PL, PT, X, PD, PI, PHI, nm)
        PI[I_PHASE, j] = PH_STUMBLED
        PI[I_REASON, j] = R_TIMEOUT
        PD[A_T_END, j] = t
        PD[A_X_END, j] = WS[WS_U, a]
    return t


# ----------------------------------------------------------------------------------
# the periodic gait on rigid ground: apex return map and its fixed point
# ----------------------------------------------------------------------------------
# (every compiled function that reaches run holds and caches its own optimised copy of the
# whole kernel, some 6 s of a cold compile each: the helpers below (footfall, _map_residual,
# find_gait, refine_gait) are inlined into the one array entry that calls them, rigid_ground,
# so that only run, apex_map and rigid_ground compile one. apex_map stays a function: the gait
# searches call it at 12 places, and inlined at each it made rigid_ground take 26 s to
# compile, against some 7 s as a copy of its own. This path is compiled strictly (no
# fast-math), so inlining cannot change its numbers.)

@njit(cache=True, nogil=True)
def apex_map(z0, m, k, l0, c, theta0, E0, dt, integ, ctrl, out):
    """One step of the apex (vertical-leg) return map on rigid ground.

    Starts in single support with the COM straight above the stance foot at height
    z0, z' = 0 and u' from E0; runs through touch-down, double support and toe-off
    to the next vertical-leg instant. out receives: [0] z there, [1] z' there,
    [2] u' there, [3] time of the step (vertical leg to vertical leg), [4] step
    length (new stance foot - old), [5] time of the touch-down, [6] time of the
    toe-off, [7] status (0 ok, else the stumble reason + 10, or 20 if no energy),
    [8] u' at the start.
    """
    for q in range(out.shape[0]):
        out[q] = np.nan
    ke = E0 - m * G * z0 - 0.5 * k * (l0 - z0) ** 2
    if ke <= 0.0 or z0 >= l0:
        out[AM_STATUS] = 20.0
        return
    ud0 = math.sqrt(2.0 * ke / m)
    out[AM_UD0] = ud0
    PD = np.zeros((NPD, 1))
    PI = np.zeros((NPI, 1), np.int64)
    PD[P_MASS, 0] = m
    PD[P_K, 0] = k
    PD[P_L0, 0] = l0
    PD[P_C, 0] = c
    PD[P_COS, 0] = math.cos(theta0)
    PD[P_SIN, 0] = math.sin(theta0)
    PD[P_E0, 0] = E0
    PD[P_T_ARRIVE, 0] = 0.0
    PD[P_X0, 0] = 0.0
    PD[P_Z0, 0] = z0
    PD[P_UD0, 0] = ud0
    PHI = np.zeros((2, 0, 1))
    X = np.zeros((NX, 1))
    e0 = np.zeros(0)
    tab = np.zeros((0, 2))
    phi_st = np.zeros((0, 0))
    ST = np.zeros((NST, 0))
    ring = np.zeros((0, 0))
    REC_T = np.zeros(0)
    REC_ST = np.zeros((0, 0))
    REC_YV = np.zeros((0, 0))
    REC_N = np.zeros(0)
    REC_P = np.zeros((0, NRP))
    EVLOG = np.zeros((8, NEV))
    C = np.zeros(NC, np.int64)
    Yb = np.zeros(0)
    Vb = np.zeros(0)
    nmax = int(6.0 / dt) + 1
    # integer options through an array, so that run is compiled once for this call and
    # for the Python callers (literal arguments would make Numba compile a second,
    # literal-specialised copy of the whole kernel)
    opts = np.array([SHAPE_SINE, 1, -1, 1 << 40], np.int64)
    gm = opts[OPT_REC_EVERY] == 1
    run((dt, nmax, integ, ctrl, opts[OPT_REC_EVERY], opts[OPT_REC_PED], gm, opts[OPT_REPAIR]),
        (e0, e0, e0, tab), opts[OPT_KIND], 1e9, (PD, PI, PHI, X), Yb, Vb, (phi_st, ST, ring),
        (REC_T, REC_ST, REC_YV, REC_N, REC_P), EVLOG, C)
    if C[C_STOP] == 1:
        out[AM_Z] = X[X_Z, 0]
        out[AM_ZD] = X[X_ZD, 0]
        out[AM_UD] = X[X_UD, 0]
        out[AM_STEP_LENGTH] = PD[F_X0 + PI[I_LEAD, 0], 0]
        for q in range(C[C_NEV]):
            if EVLOG[q, E_KIND] == EV_TD:
                out[AM_T_TD] = EVLOG[q, E_T]
            elif EVLOG[q, E_KIND] == EV_TO:
                out[AM_T_TO] = EVLOG[q, E_T]
            elif EVLOG[q, E_KIND] == EV_VLO:
                out[AM_STEP_TIME] = EVLOG[q, E_T]
        out[AM_STATUS] = 0.0
    else:
        out[AM_STATUS] = 10.0 + PI[I_REASON, 0]


@njit(cache=True, nogil=True, inline="always")
def footfall(z0, m, k, l0, c, theta0, E0, dt, integ, ctrl, n_td, T_guess, F, out):
    """The footfall of a walker's periodic gait on rigid ground, and the gait's force harmonics.

    The walker starts as in a crowd (single support, vertical leg, apex height z0,
    z' = 0, u' from E0, stance foot at x = 0) and walks on rigid ground with its forces
    recorded at every grid point. F[j] receives the vertical ground reaction force of
    one foot at tau = j dt after its touch-down (0 for tau >= Tc, the contact
    duration): the mean of the footfalls opened by touch-downs ``n_td`` and
    ``n_td + 1`` (0: the first), each the linear interpolation of its grid samples
    with F = 0 exactly at its touch-down and toe-off.

    Why a mean of two, a few steps in: the start on the apex-map fixed point imposes
    z' = 0 at vertical leg, while the damped, controlled limit cycle has a small z'
    there; the gait then alternates slightly from step to step (left and right
    footfalls differ by about 0.6 % in their first harmonic, decaying by a few per cent
    a step), around the periodic gait that the mean of two successive footfalls gives
    to about 1e-4 (against a fit over 60 steps).

    The periodic gait's total vertical force is the sum of such footfalls one step time
    T apart, so its Fourier coefficients at the harmonics h / T are those of one
    footfall over T: a_h = (1/T) int F(tau) exp(-i 2 pi h tau / T) dtau, exact for the
    piecewise-linear F (triangle-kernel factor sinc^2). With W = m g: DLF0 = a_0 / W
    (1 for a periodic gait: the mean force carries the weight), DLF_h = 2 |a_h| / W and
    phases phi_h in F_total = W (DLF0 + sum_h DLF_h sin(2 pi h (t - t_TD) / T - phi_h)).
    T and the step length are the means over the two footfalls' steps.

    T_guess [s]: the step time, to size the run ((n_td + 3) steps).
    out (NFF): [FF_TD] touch-down ``n_td``'s time after the start, [FF_TC] contact
    duration (the mean of the two), [FF_T] step time, [FF_STEP] step length, [FF_XTD]
    position of touch-down ``n_td`` (start stance foot at 0), [FF_STATUS] 0 ok, 1
    stumbled or no energy, 2 F too short for the footfall, 3 the run ended before the
    footfalls did; then DLF0-3 and the phases 1-3 [rad].
    """
    for q in range(out.shape[0]):
        out[q] = np.nan
    for j in range(F.shape[0]):
        F[j] = 0.0
    ke = E0 - m * G * z0 - 0.5 * k * (l0 - z0) ** 2
    if ke <= 0.0 or z0 >= l0 or n_td < 0:
        out[FF_STATUS] = 1.0
        return
    ud0 = math.sqrt(2.0 * ke / m)
    PD = np.zeros((NPD, 1))
    PI = np.zeros((NPI, 1), np.int64)
    PD[P_MASS, 0] = m
    PD[P_K, 0] = k
    PD[P_L0, 0] = l0
    PD[P_C, 0] = c
    PD[P_COS, 0] = math.cos(theta0)
    PD[P_SIN, 0] = math.sin(theta0)
    PD[P_E0, 0] = E0
    PD[P_T_ARRIVE, 0] = 0.0
    PD[P_X0, 0] = 0.0
    PD[P_Z0, 0] = z0
    PD[P_UD0, 0] = ud0
    PHI = np.zeros((2, 0, 1))
    X = np.zeros((NX, 1))
    e0 = np.zeros(0)
    tab = np.zeros((0, 2))
    phi_st = np.zeros((0, 0))
    ST = np.zeros((NST, 0))
    ring = np.zeros((0, 0))
    nmax = int((n_td + 3.0) * T_guess / dt) + 4
    REC_T = np.zeros(nmax + 2)
    REC_ST = np.zeros((nmax + 2, 0))
    REC_YV = np.zeros((nmax + 2, 0))
    REC_N = np.zeros(nmax + 2)
    REC_P = np.zeros((nmax + 2, NRP))
    EVLOG = np.zeros((4 * n_td + 24, NEV))
    C = np.zeros(NC, np.int64)
    Yb = np.zeros(0)
    Vb = np.zeros(0)
    # (integer options through an array, as in apex_map: one compiled copy of run)
    opts = np.array([SHAPE_SINE, 1, 0, 1 << 40, 0], np.int64)
    gm = opts[OPT_GAIT_MODE] == 1
    run((dt, nmax, integ, ctrl, opts[OPT_REC_EVERY], opts[OPT_REC_PED], gm, opts[OPT_REPAIR]),
        (e0, e0, e0, tab), opts[OPT_KIND], 1e9, (PD, PI, PHI, X), Yb, Vb, (phi_st, ST, ring),
        (REC_T, REC_ST, REC_YV, REC_N, REC_P), EVLOG, C)
    # touch-downs n_td .. n_td + 2, and the toe-offs of the feet of the first two
    t_td = np.full(3, np.nan)
    x_td = np.full(3, np.nan)
    slot = np.full(2, -1, np.int64)
    t_to = np.full(2, np.nan)
    ntd = 0
    for q in range(C[C_NEV]):
        kind = EVLOG[q, E_KIND]
        if kind == EV_TD:
            i = ntd - n_td
            if i >= 0 and i < 3:
                t_td[i] = EVLOG[q, E_T]
                x_td[i] = EVLOG[q, E_X]
                if i < 2:
                    slot[i] = int(EVLOG[q, E_SLOT])
            ntd += 1
        elif kind == EV_TO:
            for i in range(2):
                if slot[i] == int(EVLOG[q, E_SLOT]) and math.isnan(t_to[i]) and EVLOG[q, E_T] > t_td[i]:
                    t_to[i] = EVLOG[q, E_T]
        elif kind == EV_STUMBLE:
            out[FF_STATUS] = 1.0
            return
    if math.isnan(t_to[0]) or math.isnan(t_to[1]) or math.isnan(t_td[2]):
        out[FF_STATUS] = 3.0
        return
    T = 0.5 * (t_td[2] - t_td[0])
    tc0 = t_to[0] - t_td[0]
    tc1 = t_to[1] - t_td[1]
    tc = max(tc0, tc1)
    out[FF_TD] = t_td[0]
    out[FF_TC] = 0.5 * (tc0 + tc1)
    out[FF_T] = T
    out[FF_STEP] = 0.5 * (x_td[2] - x_td[0])
    out[FF_XTD] = x_td[0]
    if (F.shape[0] - 1) * dt < tc:
        out[FF_STATUS] = 2.0
        return
    nr = C[C_NREC]
    tp = np.empty(nr + 2)
    fp = np.empty(nr + 2)
    for i in range(2):
        col = RP_GRF0 if slot[i] == 0 else RP_GRF1
        ta = t_td[i]
        tb = t_to[i]
        # the foot's samples in tau: (0, 0) at touch-down, the grid points inside the
        # contact, (Tc, 0) at toe-off
        npt = 1
        tp[0] = 0.0
        fp[0] = 0.0
        for r in range(nr):
            t = REC_T[r]
            if t > ta and t < tb:
                tp[npt] = t - ta
                fp[npt] = REC_P[r, col]
                npt += 1
        tp[npt] = tb - ta
        fp[npt] = 0.0
        npt += 1
        q = 0
        for j in range(F.shape[0]):
            tau = j * dt
            if tau >= tb - ta:
                break
            while q < npt - 2 and tp[q + 1] <= tau:
                q += 1
            w = (tau - tp[q]) / (tp[q + 1] - tp[q])
            F[j] += 0.5 * (fp[q] * (1.0 - w) + fp[q + 1] * w)
    # harmonics of the periodic gait: footfalls T apart; exact for the piecewise-linear F
    wgt = m * G
    nf = int(tc / dt) + 2
    if nf > F.shape[0]:
        nf = F.shape[0]
    for h in range(4):
        om = 2.0 * math.pi * h / T
        x = om * dt
        kern = 1.0 if h == 0 else (2.0 - 2.0 * math.cos(x)) / (x * x)
        re = 0.0
        im = 0.0
        cr = 1.0  # e^{-i om j dt} by rotation (exact to rounding over one footfall)
        ci = 0.0
        rc = math.cos(x)
        rs = -math.sin(x)
        for j in range(nf):
            re += F[j] * cr
            im += F[j] * ci
            cr, ci = cr * rc - ci * rs, cr * rs + ci * rc
        re *= dt * kern / T
        im *= dt * kern / T
        if h == 0:
            out[FF_DLF0] = re / wgt
        else:
            out[FF_DLF0 + h] = 2.0 * math.sqrt(re * re + im * im) / wgt
            # 2 Re(a e^{i om t}) = 2|a| sin(om t + arg a + pi/2) = 2|a| sin(om t - phi)
            ph = -(math.atan2(im, re) + 0.5 * math.pi)
            ph = ph - 2.0 * math.pi * math.floor(ph / (2.0 * math.pi))
            out[FF_PH1 + h - 1] = ph
    out[FF_STATUS] = 0.0


@njit(cache=True, nogil=True, inline="always")
def _map_residual(z0, m, k, l0, c, theta0, E0, dt, integ, ctrl, out):
    apex_map(z0, m, k, l0, c, theta0, E0, dt, integ, ctrl, out)
    if out[AM_STATUS] != 0.0:
        return np.nan
    return out[AM_Z] - z0


@njit(cache=True, nogil=True, inline="always")
def find_gait(m, k, l0, c, theta0, E0, dt, integ, ctrl, n_scan, res):
    """Fixed point of the apex map: scan z0, then Illinois refinement, then the slope.

    res receives: [0] z0*, [1] slope dP/dz0, [2] step time, [3] step length,
    [4] u' at the apex, [5] z' residual at the returned apex, [6] number of fixed
    points found, [7] number of stable ones, [8] status (0 ok, 1 none found,
    2 only unstable), [9] TD time, [10] TO time.
    Among several fixed points the stable one with the highest apex is chosen.
    """
    for q in range(res.shape[0]):
        res[q] = np.nan
    out = np.zeros(9)
    zlo = l0 * math.sin(theta0) + 1e-4 * l0
    zhi = l0 * (1.0 - 1e-6)
    zs = np.empty(n_scan)
    rs = np.empty(n_scan)
    for q in range(n_scan):
        zs[q] = zlo + (zhi - zlo) * q / (n_scan - 1)
        rs[q] = _map_residual(zs[q], m, k, l0, c, theta0, E0, dt, integ, ctrl, out)
    nfound = 0
    nstable = 0
    best_z = np.nan
    best_slope = np.nan
    best_unst_z = np.nan
    best_unst_slope = np.nan
    for q in range(n_scan - 1, 0, -1):
        ra = rs[q - 1]
        rb = rs[q]
        if not (np.isfinite(ra) and np.isfinite(rb)):
            continue
        if ra == 0.0:
            continue
        if (ra > 0.0) == (rb > 0.0) and rb != 0.0:
            continue
        a = zs[q - 1]
        b = zs[q]
        fa = ra
        fb = rb
        side = 0
        zc = b
        ok = True
        for it in range(80):
            zc = b - fb * (b - a) / (fb - fa)
            if zc <= a or zc >= b:
                zc = 0.5 * (a + b)
            fc = _map_residual(zc, m, k, l0, c, theta0, E0, dt, integ, ctrl, out)
            if not np.isfinite(fc):
                ok = False
                break
            if abs(fc) < 1e-13 or (b - a) < 1e-13:
                break
            if (fc > 0.0) == (fa > 0.0):
                a = zc
                fa = fc
                if side == -1:
                    fb *= 0.5
                side = -1
            else:
                b = zc
                fb = fc
                if side == 1:
                    fa *= 0.5
                side = 1
        if not ok:
            continue
        nfound += 1
        dz = 1e-6 * l0
        rp = _map_residual(zc + dz, m, k, l0, c, theta0, E0, dt, integ, ctrl, out)
        rm = _map_residual(zc - dz, m, k, l0, c, theta0, E0, dt, integ, ctrl, out)
        slope = 1.0 + (rp - rm) / (2.0 * dz)
        if abs(slope) < 1.0:
            nstable += 1
            if not np.isfinite(best_z):
                best_z = zc
                best_slope = slope
        elif not np.isfinite(best_unst_z):
            best_unst_z = zc
            best_unst_slope = slope
    res[GR_N_FIXED] = nfound
    res[GR_N_STABLE] = nstable
    if nfound == 0:
        res[GR_STATUS] = 1.0
        return
    if np.isfinite(best_z):
        res[GR_STATUS] = 0.0
    else:
        best_z = best_unst_z
        best_slope = best_unst_slope
        res[GR_STATUS] = 2.0
    _map_residual(best_z, m, k, l0, c, theta0, E0, dt, integ, ctrl, out)
    res[GR_Z0] = best_z
    res[GR_SLOPE] = best_slope
    res[GR_STEP_TIME] = out[AM_STEP_TIME]
    res[GR_STEP_LENGTH] = out[AM_STEP_LENGTH]
    res[GR_APEX_SPEED] = out[AM_UD0]
    res[GR_ZD_RESIDUAL] = out[AM_ZD]
    res[GR_T_TD] = out[AM_T_TD]
    res[GR_T_TO] = out[AM_T_TO]


@njit(cache=True, nogil=True, inline="always")
def refine_gait(z_guess, m, k, l0, c, theta0, E0, dt, integ, ctrl, res):
    """Fixed point of the apex map near an estimate z_guess (secant iterations), and its slope.

    The fast path of :func:`find_gait` when a good estimate exists (interpolated from a
    table): res as find_gait's (n_fixed_points 1, n_stable 1 or 0); res[GR_STATUS] = 1 when the
    iteration leaves (l0 sin theta0, l0), stops on a failed map or does not converge in
    30 iterations (the caller then runs the full search), else 0 (stable) or 2 (unstable).
    """
    for q in range(res.shape[0]):
        res[q] = np.nan
    out = np.zeros(9)
    zlo = l0 * math.sin(theta0) + 1e-4 * l0
    zhi = l0 * (1.0 - 1e-6)
    a = z_guess
    b = z_guess + 1e-4 * l0
    if not (a > zlo and b < zhi):
        res[GR_STATUS] = 1.0
        return
    fa = _map_residual(a, m, k, l0, c, theta0, E0, dt, integ, ctrl, out)
    fb = _map_residual(b, m, k, l0, c, theta0, E0, dt, integ, ctrl, out)
    ok = False
    for it in range(30):
        if not (np.isfinite(fa) and np.isfinite(fb)) or fb == fa:
            break
        zc = b - fb * (b - a) / (fb - fa)
        if not (zc > zlo and zc < zhi):
            break
        fc = _map_residual(zc, m, k, l0, c, theta0, E0, dt, integ, ctrl, out)
        a, fa = b, fb
        b, fb = zc, fc
        if np.isfinite(fc) and (abs(fc) < 1e-13 or abs(b - a) < 1e-13):
            ok = True
            break
    if not ok:
        res[GR_STATUS] = 1.0
        return
    zc = b
    dz = 1e-6 * l0
    rp = _map_residual(zc + dz, m, k, l0, c, theta0, E0, dt, integ, ctrl, out)
    rm = _map_residual(zc - dz, m, k, l0, c, theta0, E0, dt, integ, ctrl, out)
    slope = 1.0 + (rp - rm) / (2.0 * dz)
    _map_residual(zc, m, k, l0, c, theta0, E0, dt, integ, ctrl, out)
    res[GR_Z0] = zc
    res[GR_SLOPE] = slope
    res[GR_STEP_TIME] = out[AM_STEP_TIME]
    res[GR_STEP_LENGTH] = out[AM_STEP_LENGTH]
    res[GR_APEX_SPEED] = out[AM_UD0]
    res[GR_ZD_RESIDUAL] = out[AM_ZD]
    res[GR_N_FIXED] = 1.0
    res[GR_N_STABLE] = 1.0 if abs(slope) < 1.0 else 0.0
    res[GR_STATUS] = 0.0 if abs(slope) < 1.0 else 2.0
    res[GR_T_TD] = out[AM_T_TD]
    res[GR_T_TO] = out[AM_T_TO]


@njit(cache=True, nogil=True)
def rigid_ground(task, z0, m, k, l0, c, theta0, E0, dt, integ, ctrl, n, T_guess, F, out):
    """Walkers on rigid ground, one per row: the one compiled entry of every rigid-ground task.

    (Each compiled function that reaches run holds its own optimised copy of the kernel,
    some 6 s of a cold compile and 0.9 MB of cache: the tasks share this one.)
    task RG_APEX_MAP: one step of the apex map (:func:`apex_map`) from z0[q], out (n, NAM);
    RG_FIND_GAIT: the periodic gait (:func:`find_gait`, n z0 samples in the scan), out (n, NGR);
    RG_REFINE_GAIT: the periodic gait from the estimate z0[q] (:func:`refine_gait`), out (n, NGR);
    RG_FOOTFALL: the footfall of the gait at apex height z0[q] (:func:`footfall`, touch-down n,
    step time T_guess[q]), F (n, n_tau), out (n, NFF).
    Walker q: m[q] [kg], k[q] [N/m], l0[q] [m], c[q] [N s/m], theta0[q] [rad], E0[q] [J]. Arrays
    a task does not use may have no columns (F) or any values (z0, T_guess) but one row per walker.
    """
    for q in range(m.shape[0]):
        if task == RG_APEX_MAP:
            apex_map(z0[q], m[q], k[q], l0[q], c[q], theta0[q], E0[q], dt, integ, ctrl, out[q])
        elif task == RG_FIND_GAIT:
            find_gait(m[q], k[q], l0[q], c[q], theta0[q], E0[q], dt, integ, ctrl, n, out[q])
        elif task == RG_REFINE_GAIT:
            refine_gait(z0[q], m[q], k[q], l0[q], c[q], theta0[q], E0[q], dt, integ, ctrl, out[q])
        else:
            footfall(z0[q], m[q], k[q], l0[q], c[q], theta0[q], E0[q], dt, integ, ctrl, n, T_guess[q], F[q],
                     out[q])
