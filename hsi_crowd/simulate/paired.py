"""Paired force models: the same crowd on the same deck as forces that do not feel it.

Every crowd realization can be run, beside the interacting (HSI) simulation, through two
force models without interaction, on the same walkers (bodies, arrival times, gaits):

* ``moving_force`` -- the *footfall moving load*: each walker's own periodic rigid-ground
  ground reaction force, footfall by footfall, at its own foot positions along its own
  path from its own start (the footfall of :func:`hsi_crowd.kernel.engine.footfalls`: the mean
  of two successive footfalls a few steps after the start, on rigid ground);
* ``harmonic_load`` -- a design guide's harmonic walking force
  ``-W (1 + sum_h alpha_h sin(h theta - phi_h))`` at the walker's own pacing frequency,
  body weight and speed, with a phase ``psi`` drawn per walker (see
  :data:`HARMONIC_LOAD_MODELS`).

The deck alone is linear: both are integrated with the exact modal recurrence for a load
piecewise linear between the grid samples (:mod:`hsi_crowd.kernel._deck_kernel`), and give the
station statistics of the coupled kernel (peak and RMS acceleration and displacement,
maximum 1 s running RMS) under the names of :func:`statistic_name`.

Conventions (decisions, stated once)
------------------------------------
* **Same people.** Only the walkers with a stable periodic gait (the ones the HSI run
  walks) load the deck. Walker ``j`` starts at the first grid instant at or after its
  arrival, ``approach_steps`` of its steps before the deck, as in the HSI run. Nobody
  stumbles in a force model.
* **Own gait.** Step time ``T``, step length ``s`` (so pacing frequency ``1/T`` and speed
  ``s/T``) and the footfall are those of the walker's periodic gait on rigid ground, from
  the same integrator, time step and control law (the means over the two footfalls'
  steps). Footfall ``m`` touches down at ``t_TD + m T`` at ``x_TD + m s``, anchored on the
  computed footfall (touch-down :data:`FOOTFALL_TD` after the start).
* **Harmonic load position** follows the centre of mass: ``x0 + (s/T)(t - t_start)``; the
  load is on the deck while ``0 <= x <= L``. The static weight is part of the load, as it
  is of the footfalls and of the HSI walkers.
* **Phases.** ``psi ~ U(0, 2 pi)`` per *sampled* walker, in arrival order, drawn from the
  realization's own paired stream (:func:`paired_seed`: child ``PAIRED_SPAWN`` of the
  realization's SeedSequence), so that the HSI draws, and every HSI value, are exactly
  those of a run without paired models. ``h theta`` with ``theta = 2 pi t / T + psi``:
  a random time shift of the whole periodic force.
* **Window.** The grid ``t_n = n dt`` from 0 until the last load has left the deck, and at
  least the HSI run's own window, so that statistics compare like with like.
* **Families.** Where a population's gait depends on ``theta0`` alone (the gait-table
  family of :class:`hsi_crowd.model.gait.GaitTable`), the footfalls are interpolated from a
  table over ``theta0`` (:class:`FootfallTable`, per unit weight in normalised time,
  cubic in ``theta0``); otherwise computed exactly for every distinct walker.
"""

from __future__ import annotations

import functools
import logging
import math
from dataclasses import dataclass

import numpy as np

from hsi_crowd.crowd.walkers import Walkers
from hsi_crowd.kernel import engine
from hsi_crowd.model.pedestrian import eq8_leg_stiffness
from hsi_crowd.model.solver import SolverSettings
from hsi_crowd.variables import PAIRED_MODEL_NAMES

__all__ = [
    "PAIRED_MODELS",
    "HARMONIC_LOAD_MODELS",
    "PairedModels",
    "Footfalls",
    "FootfallTable",
    "footfalls_exact",
    "footfall_table",
    "harmonic_amplitudes",
    "paired_seed",
    "paired_statistics",
    "statistic_name",
    "STATION_STATISTICS",
    "FOOTFALL_TD",
    "PAIRED_SPAWN",
    "DLF_HARMONICS",
]

log = logging.getLogger(__name__)

#: The force models that can be paired with the HSI run, with what they are.
PAIRED_MODELS = {
    "moving_force": "footfall moving load (each walker's own periodic rigid-ground footfalls)",
    "harmonic_load": "harmonic load (a design guide's load factors at each walker's own gait)",
}
#: The station statistics every model gives (the HSI names; a paired model adds _<model>).
STATION_STATISTICS = (
    "peak_acceleration",
    "max_1s_rms_acceleration",
    "rms_acceleration",
    "peak_displacement",
    "rms_displacement",
)
#: Touch-down (counted from 0 at the start) that opens the computed footfall: with the
#: default 3 approach steps, the first footfall on the deck, had the deck been rigid.
FOOTFALL_TD = 3
#: Spawn key appended to a realization's SeedSequence for the paired models' draws.
PAIRED_SPAWN = 1
#: Harmonics of the walkers' own force reported (DLF 1-3).
DLF_HARMONICS = 3


def _young_2001(f):
    """Mean DLFs of Young (2001) at the harmonics' own frequencies h f (h = 1..4)."""
    from hsi_crowd.crowd.measured import young_2001_dlf

    return np.stack([young_2001_dlf(f, h) for h in (1, 2, 3, 4)], axis=-1)


#: Harmonic load models: name -> (description with source, phases [rad], amplitudes as a
#: function of the step frequency [Hz] -> (n, n_harmonics) load factors [-]).
HARMONIC_LOAD_MODELS = {
    "setra": (
        "Setra (2006) / Bachmann & Ammann (1987): 0.4, 0.1, 0.1 of the weight at f, 2f, 3f; phases 0, pi/2, pi/2",
        (0.0, math.pi / 2, math.pi / 2),
        lambda f: np.tile([0.4, 0.1, 0.1], (np.size(f), 1)),
    ),
    "hivoss": (
        "HiVoSS (2008): 280 N per 700 N pedestrian (0.4 of the weight) at f and, through the "
        "reduction factor's 0.25 plateau of the second-harmonic range, 0.1 at 2f; phases 0, pi/2",
        (0.0, math.pi / 2),
        lambda f: np.tile([0.4, 0.1], (np.size(f), 1)),
    ),
    "young2001": (
        "Young (2001) mean DLFs (CCIP-016's design values are their 75th percentiles): "
        "0.37 (f - 0.95) <= 0.5, 0.054 + 0.0044 (2f), 0.026 + 0.0050 (3f), 0.010 + 0.0051 (4f); "
        "phases 0, pi/2, pi/2, pi/2 (none given: Bachmann & Ammann's)",
        (0.0, math.pi / 2, math.pi / 2, math.pi / 2),
        _young_2001,
    ),
}


def harmonic_amplitudes(name: str, step_frequency) -> tuple[np.ndarray, np.ndarray]:
    """Load factors (n, n_harmonics) [-] and phases (n_harmonics,) [rad] of a harmonic model."""
    if name not in HARMONIC_LOAD_MODELS:
        raise ValueError(
            f"harmonic_load = {name!r}: unknown harmonic load model; allowed {', '.join(sorted(HARMONIC_LOAD_MODELS))}"
        )
    _, phases, amp = HARMONIC_LOAD_MODELS[name]
    a = np.atleast_2d(np.asarray(amp(np.atleast_1d(np.asarray(step_frequency, float))), float))
    return a, np.asarray(phases, float)


def statistic_name(stat: str, model: str) -> str:
    """Store name of a station statistic under a model ('hsi': the bare HSI name)."""
    return stat if model == "hsi" else f"{stat}_{model}"


@dataclass(frozen=True)
class PairedModels:
    """Which force models run beside the HSI simulation, and how.

    Parameters
    ----------
    models : tuple of str
        A subset of :data:`PAIRED_MODELS` (empty: none, the HSI run alone).
    harmonic_load : str
        The harmonic load model, a key of :data:`HARMONIC_LOAD_MODELS`.
    """

    models: tuple = PAIRED_MODEL_NAMES
    harmonic_load: str = "setra"

    def __post_init__(self):
        models = tuple(self.models) if not isinstance(self.models, str) else (self.models,)
        for m in models:
            if m not in PAIRED_MODELS:
                raise ValueError(
                    f"paired model = {m!r}: unknown load model; allowed {', '.join(PAIRED_MODELS)} (or none)"
                )
        if len(set(models)) != len(models):
            raise ValueError(f"paired models = {list(models)!r}: each model once")
        object.__setattr__(self, "models", tuple(m for m in PAIRED_MODELS if m in models))
        if self.harmonic_load not in HARMONIC_LOAD_MODELS:
            raise ValueError(
                f"harmonic_load = {self.harmonic_load!r}: unknown harmonic load model; allowed "
                f"{', '.join(sorted(HARMONIC_LOAD_MODELS))}"
            )

    @property
    def active(self) -> bool:
        return bool(self.models)

    def to_dict(self) -> dict:
        return {"models": list(self.models), "harmonic_load": self.harmonic_load}


NO_PAIRED_MODELS = PairedModels(models=())


def paired_seed(seed) -> np.random.SeedSequence:
    """The paired models' SeedSequence of a realization seeded by ``seed``.

    Child :data:`PAIRED_SPAWN` of the seed's SeedSequence (``SeedSequence(entropy,
    spawn_key=key + (PAIRED_SPAWN,))``), derived without touching the seed's own stream:
    an int or SeedSequence gives its own, a Generator that of its bit generator. None
    gives fresh entropy.
    """
    if isinstance(seed, np.random.Generator):
        seed = seed.bit_generator.seed_seq
    if isinstance(seed, (int, np.integer)) and not isinstance(seed, bool):
        seed = np.random.SeedSequence(int(seed))
    if isinstance(seed, np.random.SeedSequence):
        return np.random.SeedSequence(seed.entropy, spawn_key=tuple(seed.spawn_key) + (PAIRED_SPAWN,))
    if seed is None:
        return np.random.SeedSequence()
    raise TypeError(f"seed = {seed!r}: need int, numpy SeedSequence, Generator or None")


# ----------------------------------------------------------------------------------
# footfalls
# ----------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class Footfalls:
    """Each walker's periodic rigid-ground footfall (arrays over the walkers, SI).

    ``force[w, j]`` is the vertical ground reaction force [N] of one foot at
    ``tau = j dt`` after its touch-down (0 after toe-off); ``t_td`` [s] and ``x_td`` [m]
    the time and position of that touch-down (number :data:`FOOTFALL_TD`) after the
    walker's start (time of start 0, start stance foot at 0); ``step_time`` [s],
    ``step_length`` [m], ``contact_time`` [s]; ``dlf`` (n, 4) DLF0..DLF3 [-] and
    ``phase`` (n, 3) [rad] of the total force (see :func:`hsi_crowd.kernel._kernel.footfall`).
    ``valid`` is False for a walker whose gait does not last :data:`FOOTFALL_TD` + 2
    steps on rigid ground (its values NaN): it stumbles on the approach in the HSI run
    too, and loads no paired model.
    """

    force: np.ndarray
    dt: float
    t_td: np.ndarray
    x_td: np.ndarray
    step_time: np.ndarray
    step_length: np.ndarray
    contact_time: np.ndarray
    dlf: np.ndarray
    phase: np.ndarray
    valid: np.ndarray

    @property
    def n(self) -> int:
        return int(self.t_td.size)

    @property
    def step_frequency(self) -> np.ndarray:
        """Pacing frequency of the rigid-ground gait. [Hz]"""
        return 1.0 / self.step_time

    @property
    def speed(self) -> np.ndarray:
        """Mean walking speed of the rigid-ground gait. [m/s]"""
        return self.step_length / self.step_time

    @classmethod
    def empty(cls, dt: float) -> Footfalls:
        e = np.zeros(0)
        return cls(np.zeros((0, 2)), float(dt), e, e, e, e, e, np.zeros((0, 4)), np.zeros((0, 3)), np.zeros(0, bool))

    @classmethod
    def merge(cls, parts, index, n) -> Footfalls:
        """Walkers ``index[i]`` (of ``n``) from ``parts[i]``: one container in walker order."""
        nt = max(p.force.shape[1] for p in parts)
        out = {k: np.full(n, np.nan) for k in ("t_td", "x_td", "step_time", "step_length", "contact_time")}
        F = np.zeros((n, nt))
        dlf = np.full((n, 4), np.nan)
        phase = np.full((n, 3), np.nan)
        valid = np.zeros(n, bool)
        for p, ix in zip(parts, index):
            F[ix, : p.force.shape[1]] = p.force
            for k in out:
                out[k][ix] = getattr(p, k)
            dlf[ix] = p.dlf
            phase[ix] = p.phase
            valid[ix] = p.valid
        return cls(F, parts[0].dt, dlf=dlf, phase=phase, valid=valid, **out)


def _n_tau(step_time, dt):
    # a footfall lasts less than two steps (one step plus the double support)
    return int(math.ceil(2.0 * float(np.max(step_time, initial=0.0)) / dt)) + 4


def footfalls_exact(walkers, solver: SolverSettings) -> Footfalls:
    """Footfalls computed walker by walker (identical parameter sets once) on rigid ground.

    ``walkers``: :class:`hsi_crowd.crowd.walkers.Walkers` with their periodic gaits (the apex
    height starts the run, the step time sizes it).
    """
    w = walkers
    cols = [
        np.ascontiguousarray(a, float)
        for a in (w.apex_height, w.mass, w.k_leg, w.leg_length, w.c_leg, w.theta0, w.energy, w.step_time)
    ]
    n = cols[0].size
    if n == 0:
        return Footfalls.empty(solver.dt)
    key = np.stack(cols, axis=1)
    uniq, inv = np.unique(key, axis=0, return_inverse=True)
    inv = inv.reshape(-1)
    F, r = engine.footfalls(*(uniq[:, i] for i in range(8)), solver, FOOTFALL_TD, _n_tau(uniq[:, 7], solver.dt))
    bad = r["status"] != 0
    if bad.any():
        log.debug(
            "%d of %d distinct walkers without a rigid-ground footfall (status %s)",
            int(bad.sum()),
            bad.size,
            sorted(set(r["status"][bad].tolist())),
        )
    ok = ~bad[inv]
    return Footfalls(
        force=np.where(ok[:, None], F[inv], 0.0),
        dt=float(solver.dt),
        t_td=r["t_td"][inv],
        x_td=r["x_td"][inv],
        step_time=r["step_time"][inv],
        step_length=r["step_length"][inv],
        contact_time=r["contact_time"][inv],
        dlf=r["dlf"][inv],
        phase=r["phase"][inv],
        valid=ok,
    )


#: points of the normalised time tau / Tc of a footfall table
_NU = 1025
#: columns of a footfall table's scalars: times [s], step length and touch-down position
#: [m], DLF0..DLF3 [-], phases 1..3 [rad]
_TABLE_COLUMNS = (
    "t_td",
    "contact_time",
    "step_time",
    "step_length",
    "x_td",
    "dlf0",
    "dlf1",
    "dlf2",
    "dlf3",
    "phase1",
    "phase2",
    "phase3",
)
_DLFS = slice(5, 9)
_PHASES = slice(9, 12)


@dataclass(frozen=True, eq=False)
class FootfallTable:
    """Footfalls per unit weight over the angle of attack, for one gait-table family.

    Built on the stable nodes of a :class:`hsi_crowd.model.gait.GaitTable` (the gait, and the
    force per unit weight, then depend on theta0 alone): profiles ``F / W`` at normalised
    times ``u = tau / Tc`` (``_NU`` points), contact and step times, step lengths, the
    touch-down's time and position, DLFs and phases, interpolated cubically in theta0.
    """

    theta0: np.ndarray  # [rad] stable nodes
    profile: np.ndarray  # (n_nodes, _NU) [-] F / W at u
    scalars: np.ndarray  # (n_nodes, 12) the footfalls' scalars, columns _TABLE_COLUMNS (phases last)
    dt: float

    @classmethod
    def build(cls, table) -> FootfallTable:
        """From a GaitTable: exact footfalls of its stable nodes (80 kg walkers)."""
        lo, hi = table.stable_range
        sel = (table.status == 0) & (table.theta0 >= lo) & (table.theta0 <= hi)
        th = table.theta0[sel]
        m = np.full(th.size, 80.0)
        l0 = np.full(th.size, table.leg_length)
        k = eq8_leg_stiffness(th, l0, factor=table.k_factor)  # the table's 80 kg walker
        s = table.solver
        ff = footfalls_exact(
            Walkers(
                mass=m,
                leg_length=l0,
                damping_ratio=np.full(th.size, table.damping_ratio),
                theta0=th,
                k_leg=k,
                energy=table.energy_per_mass * m,
                apex_height=table.apex_height[sel],
                step_time=table.step_time[sel],
            ),
            s,
        )
        # the widest run of nodes with a footfall (the gait table's stable range can hold
        # gaits that stumble within a few steps from the apex-map start: no swing clearance)
        run = _widest_run(ff.valid)
        th, ff = th[run], _take(ff, run)
        u = np.linspace(0.0, 1.0, _NU)
        prof = np.empty((th.size, _NU))
        tau = np.arange(ff.force.shape[1]) * s.dt
        for i in range(th.size):
            f = ff.force[i] / (80.0 * engine.G)
            tc = ff.contact_time[i]
            # the sampled footfall with its exact zero at toe-off
            jj = tau < tc
            prof[i] = np.interp(u * tc, np.append(tau[jj], tc), np.append(f[jj], 0.0))
        rows = np.column_stack([ff.t_td, ff.contact_time, ff.step_time, ff.step_length, ff.x_td, ff.dlf, ff.phase])
        return cls(th, prof, rows, s.dt)

    def covers(self, theta0) -> np.ndarray:
        """True where theta0 [rad] lies inside the table (between its first and last node)."""
        theta0 = np.asarray(theta0, float)
        if self.theta0.size < 4:
            return np.zeros(theta0.shape, bool)
        return (theta0 >= self.theta0[0]) & (theta0 <= self.theta0[-1])

    @functools.cached_property
    def _splines(self):
        """The cubic splines over theta0 of the scalars (phases unwrapped across the nodes:
        they are continuous in theta0) and of the profiles, built once per table."""
        from scipy.interpolate import CubicSpline

        rows = self.scalars.copy()
        rows[:, _PHASES] = np.unwrap(rows[:, _PHASES], axis=0)
        return CubicSpline(self.theta0, rows, axis=0), CubicSpline(self.theta0, self.profile, axis=0)

    def footfalls(self, theta0, mass) -> Footfalls:
        """Interpolated footfalls of walkers of angle of attack theta0 [rad] (inside the
        table, :meth:`covers`) and mass [kg]."""
        theta0 = np.asarray(theta0, float)
        mass = np.asarray(mass, float)
        if theta0.size == 0:
            return Footfalls.empty(self.dt)
        if not np.all(self.covers(theta0)):
            raise ValueError("theta0 outside the footfall table's range")
        rows, prof = self._splines
        r = rows(theta0)
        r[:, _PHASES] %= 2 * np.pi
        p = prof(theta0)
        col = {name: r[:, i] for i, name in enumerate(_TABLE_COLUMNS[:5])}
        tc = col["contact_time"]
        nt = _n_tau(col["step_time"], self.dt)
        tau = np.arange(nt) * self.dt
        F = np.zeros((theta0.size, nt))
        wgt = mass * engine.G
        u = np.linspace(0.0, 1.0, _NU)
        # each walker's samples before its toe-off (tau is sorted: a prefix of it)
        n_on = np.searchsorted(tau, tc, side="left")
        for i in range(theta0.size):
            k = n_on[i]
            F[i, :k] = wgt[i] * np.interp(tau[:k] / tc[i], u, p[i])
        return Footfalls(
            force=F,
            dt=float(self.dt),
            **{k: v.copy() for k, v in col.items()},
            dlf=r[:, _DLFS].copy(),
            phase=r[:, _PHASES].copy(),
            valid=np.ones(theta0.size, bool),
        )


def _widest_run(ok) -> slice:
    best, cur, start, bs = 0, 0, 0, 0
    for i, v in enumerate(ok):
        cur = cur + 1 if v else 0
        if cur == 1:
            start = i
        if cur > best:
            best, bs = cur, start
    return slice(bs, bs + best)


def _take(ff: Footfalls, ix) -> Footfalls:
    return Footfalls(
        ff.force[ix],
        ff.dt,
        ff.t_td[ix],
        ff.x_td[ix],
        ff.step_time[ix],
        ff.step_length[ix],
        ff.contact_time[ix],
        ff.dlf[ix],
        ff.phase[ix],
        ff.valid[ix],
    )


@functools.lru_cache(maxsize=16)
def footfall_table(energy_per_mass, leg_length, damping_ratio, k_factor, solver: SolverSettings) -> FootfallTable:
    """The footfall table of a gait-table family (built from :func:`hsi_crowd.simulate.crowd.gait_table`)."""
    from hsi_crowd.simulate.crowd import gait_table

    log.info(
        "building the footfall table (e = %.4g J/kg, l0 = %.4g m, xi = %.3g)",
        energy_per_mass,
        leg_length,
        damping_ratio,
    )
    return FootfallTable.build(gait_table(energy_per_mass, leg_length, damping_ratio, k_factor, solver))


# ----------------------------------------------------------------------------------
# the paired responses of one crowd
# ----------------------------------------------------------------------------------
def _start_times(arrival, dt):
    """The first grid instants at or after the arrivals (the HSI kernel's rule)."""
    return np.ceil(np.asarray(arrival, float) / dt - 1e-12) * dt


def paired_statistics(
    bridge,
    walkers,
    footfalls: Footfalls,
    spec: PairedModels,
    solver: SolverSettings,
    stations,
    *,
    seed=None,
    accepted=None,
    n_samples_min=0,
    rms_window=1.0,
    time_series=False,
) -> dict:
    """Station statistics of the paired force models of one crowd.

    Parameters
    ----------
    bridge : ModalModel
    walkers : hsi_crowd.crowd.walkers.Walkers
        The walkers the HSI run walks (mass, arrival, start :meth:`~hsi_crowd.crowd.walkers.Walkers.start_x`).
    footfalls : Footfalls
        Their rigid-ground footfalls (same order).
    spec : PairedModels
    solver : SolverSettings
    stations : sequence of float  [m]
    seed : int, SeedSequence, Generator or None
        The realization's seed; the phases come from :func:`paired_seed` of it.
    accepted : bool array, optional
        Which of the sampled walkers (accepted or not, in arrival order: one phase each)
        are ``walkers`` (default: all of them).
    n_samples_min : int
        Grid samples at least (the HSI run's).
    time_series : bool
        Also return the stations' displacement and acceleration, ``(n, 2 n_stations)``.

    Returns
    -------
    dict
        ``model -> {statistic -> array over the stations}`` for the models of ``spec``,
        plus ``"_time"`` (the grid, if ``time_series``), ``"_series"`` (``model -> array``),
        ``"_phase"`` (psi of each walker [rad]) and ``"_n_samples"``.
    """
    dt = solver.dt
    span = float(bridge.span)
    om, xi, Mm, kind, tab, _ = bridge.kernel_arrays()
    om, xi, Mm = (np.ascontiguousarray(a, float) for a in (om, xi, Mm))
    tab = np.ascontiguousarray(tab, float)
    nm = om.size
    stations = np.atleast_1d(np.asarray(stations, float))
    phi_st = np.ascontiguousarray(bridge.mode_shapes(stations).T)
    nwin = int(round(rms_window / dt))
    n = walkers.n
    if accepted is None:
        accepted = np.ones(n, bool)
    accepted = np.asarray(accepted, bool)
    if int(accepted.sum()) != n:
        raise ValueError(f"accepted marks {int(accepted.sum())} walkers, the crowd has {n}")
    rng = np.random.default_rng(paired_seed(seed))
    psi = rng.uniform(0.0, 2.0 * np.pi, size=accepted.size)[accepted]
    t0 = _start_times(walkers.arrival, dt)
    x0 = walkers.start_x(solver.approach_steps)
    ok = footfalls.valid
    T = np.where(ok, footfalls.step_time, 1.0)
    s = np.where(ok, footfalls.step_length, 1.0)
    v = s / T
    # every footfall on the deck: touch-down m steps from the computed one, walker by
    # walker (in walker order, each in step order: m from m_lo to m_hi)
    wv = np.flatnonzero(ok)
    xa = x0[wv] + footfalls.x_td[wv]
    m_lo = np.ceil(-xa / s[wv] - 1e-9).astype(np.int64)
    m_hi = np.floor((span - xa) / s[wv] + 1e-9).astype(np.int64)
    cnt = np.maximum(m_hi - m_lo + 1, 0)
    k = np.repeat(np.arange(wv.size), cnt)  # the footfall's walker, as an index into wv
    m = np.arange(k.size) - np.repeat(np.cumsum(cnt) - cnt, cnt) + m_lo[k]
    x = xa[k] + m * s[wv][k]
    keep = (x >= 0.0) & (x <= span)
    k, m = k[keep], m[keep]
    ff_t = (t0[wv] + footfalls.t_td[wv])[k] + m * T[wv][k]
    ff_w = wv[k].astype(np.int64)
    ff_x = x[keep]
    # the harmonic loads: on the deck while the centre of mass is (walkers without a
    # footfall: never)
    t_on = np.where(ok, t0 - x0 / v, np.inf)
    t_off = np.where(ok, t0 + (span - x0) / v, -np.inf)
    t_need = max(float(np.max(ff_t + footfalls.contact_time[ff_w], initial=0.0)), float(np.max(t_off[ok], initial=0.0)))
    ns = max(int(n_samples_min), int(math.ceil(t_need / dt)) + 2)
    out = {"_n_samples": ns, "_phase": psi, "_series": {}}
    if time_series:
        out["_time"] = np.arange(ns) * dt
    for model in spec.models:
        q = np.zeros((nm, ns))
        if model == "moving_force" and ff_t.size and nm:
            phi = np.ascontiguousarray(bridge.mode_shapes(ff_x).T)
            order = np.argsort(ff_t, kind="stable")
            engine.footfall_modal_loads(q, dt, ff_t[order], ff_w[order], phi[order], footfalls.force)
        elif model == "harmonic_load" and ok.any() and nm:
            alphas, phases = harmonic_amplitudes(spec.harmonic_load, 1.0 / T)
            engine.harmonic_modal_loads(
                q,
                dt,
                weight=(np.asarray(walkers.mass, float) * engine.G)[ok],
                frequency=(1.0 / T)[ok],
                phase=psi[ok],
                t0=t0[ok],
                t_on=t_on[ok],
                t_off=t_off[ok],
                x0=x0[ok],
                speed=v[ok],
                alphas=alphas[ok],
                phases=phases,
                deck=(kind, tab),
                span=span,
            )
        stats, rec = engine.deck_response(q, dt, om, xi, Mm, phi_st, nwin, time_series)
        out[model] = stats
        if time_series:
            out["_series"][model] = rec
    return out
