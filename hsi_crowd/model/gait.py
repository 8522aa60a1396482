"""The periodic gait on rigid ground: the apex return map and its fixed point (MODEL.md 5).

A walker starts in single support at vertical leg orientation (COM straight above
the stance foot, ``z' = 0``, ``u'`` from ``E0``) at apex height ``z0``; one step
later, at the next vertical-leg instant, it is at ``P(z0)``. The periodic gait is
the root of ``P(z0) - z0``, found by a scan of ``z0`` over ``(l0 sin theta0, l0)``
and Illinois refinement, all compiled. ``dP/dz0`` (central difference) is its
stability slope: ``|slope| < 1`` is a stable gait. Among several fixed points the
stable one with the highest apex is taken. The map is computed with the same
integrator, time step and control law as the run that will start on it, so the
walker enters the approach exactly on its discrete limit cycle.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np

from hsi_crowd.kernel import engine
from hsi_crowd.kernel.engine import GAIT_NONE, GAIT_STABLE, GAIT_UNSTABLE, N_SCAN  # noqa: F401 (N_SCAN: the scan's size)
from hsi_crowd.model.pedestrian import Walker, eq8_leg_stiffness, leg_damping_coefficient
from hsi_crowd.model.solver import SolverSettings

__all__ = ["Gait", "NoGaitError", "find_gait", "find_gaits", "apex_map", "GaitTable"]

log = logging.getLogger(__name__)


class NoGaitError(ValueError):
    """The parameter set has no periodic gait (or none that is stable)."""


@dataclass(frozen=True)
class Gait:
    """The periodic gait of a walker on rigid ground.

    Attributes
    ----------
    apex_height : float  COM height z0 at vertical leg orientation. [m]
    apex_speed : float  Horizontal COM speed there. [m/s]
    stability_slope : float  dP/dz0 of the apex return map at the fixed point. [-]
    step_time : float  Duration of one step. [s]
    step_length : float  Distance between successive foot points. [m]
    td_time, to_time : float  Touch-down and toe-off instants after the apex. [s]
    z_velocity_residual : float  z' at the returned apex (0 for a symmetric gait). [m/s]
    n_fixed_points, n_stable : int
    """

    apex_height: float
    apex_speed: float
    stability_slope: float
    step_time: float
    step_length: float
    td_time: float
    to_time: float
    z_velocity_residual: float
    n_fixed_points: int
    n_stable: int

    @property
    def step_frequency(self) -> float:
        """Pacing (step) frequency. [Hz]"""
        return 1.0 / self.step_time

    @property
    def speed(self) -> float:
        """Mean walking speed. [m/s]"""
        return self.step_length / self.step_time

    @property
    def stable(self) -> bool:
        return abs(self.stability_slope) < 1.0

    @property
    def double_support_time(self) -> float:
        """Duration of double support. [s]"""
        return self.to_time - self.td_time


def _params(walker: Walker):
    return (walker.mass, walker.k_leg, walker.leg_length, walker.c_leg, walker.theta0, walker.energy)


def apex_map(walker: Walker, z0: float, solver: SolverSettings = SolverSettings()) -> dict:
    """One evaluation of the apex return map (diagnostics and tests; see :func:`hsi_crowd.kernel.engine.apex_map`)."""
    return engine.apex_map(z0, *_params(walker), solver)


def _gait_from_row(r) -> Gait:
    return Gait(
        apex_height=float(r["apex_height"]),
        apex_speed=float(r["apex_speed"]),
        stability_slope=float(r["stability_slope"]),
        step_time=float(r["step_time"]),
        step_length=float(r["step_length"]),
        td_time=float(r["td_time"]),
        to_time=float(r["to_time"]),
        z_velocity_residual=float(r["z_velocity_residual"]),
        n_fixed_points=int(r["n_fixed_points"]),
        n_stable=int(r["n_stable"]),
    )


def find_gait(walker: Walker, solver: SolverSettings = SolverSettings(), require_stable=False) -> Gait:
    """The periodic gait of ``walker`` (raises :class:`NoGaitError` if there is none)."""
    res = engine.find_gaits(*_params(walker), solver)[0]
    status = int(res["status"])
    desc = (
        f"mass {walker.mass} kg, theta0 {walker.theta0_deg:.3f} deg, k_leg {walker.k_leg:.1f} N/m, "
        f"E0 {walker.energy} J, l0 {walker.leg_length} m, leg damping ratio {walker.leg_damping_ratio}"
    )
    if status == GAIT_NONE:
        raise NoGaitError(f"no periodic gait: the apex return map has no fixed point for {desc}")
    gait = _gait_from_row(res)
    if status == GAIT_UNSTABLE:
        if require_stable:
            raise NoGaitError(f"no stable periodic gait (slope {gait.stability_slope:.3f}) for {desc}")
        log.warning("only an unstable periodic gait exists (slope %.3f) for %s", gait.stability_slope, desc)
    return gait


def find_gaits(mass, k_leg, leg_length, c_leg, theta0, energy, solver: SolverSettings = SolverSettings()):
    """Gaits of many walkers at once (compiled loop): a structured array (fields of
    :data:`hsi_crowd.kernel.engine.GAIT_DTYPE`: apex_height, apex_speed, stability_slope,
    step_time, step_length, status 0 stable / 1 none / 2 only unstable, ...)."""
    return engine.find_gaits(mass, k_leg, leg_length, c_leg, theta0, energy, solver)


# ----------------------------------------------------------------------------------
# many walkers: a table over the angle of attack, interpolation, and a check
# ----------------------------------------------------------------------------------


@dataclass(frozen=True)
class GaitTable:
    """Periodic gaits over the angle of attack for one dimensionless walker family.

    With ``k_leg = factor * eq8(theta0) * m / 80 kg`` and ``E0 = e m`` the equations of
    motion divided by the body mass do not contain the mass, so for fixed energy per
    mass ``e``, leg length, leg damping ratio and stiffness factor the gait depends on
    theta0 alone. The table holds it on a grid of theta0; :meth:`gaits` interpolates
    the apex height (cubic) and *checks* the result with one evaluation of the apex
    return map at the interpolated height: a residual above ``check_tol`` falls back
    to the exact root finder for that walker.
    """

    theta0: np.ndarray  # [rad] grid
    apex_height: np.ndarray  # [m]
    slope: np.ndarray  # [-]
    step_time: np.ndarray  # [s]
    status: np.ndarray  # 0 stable, 1 none, 2 only unstable
    energy_per_mass: float  # [J/kg]
    leg_length: float  # [m]
    damping_ratio: float  # [-]
    k_factor: float  # [-]
    solver: SolverSettings

    @classmethod
    def build(
        cls,
        energy_per_mass,
        leg_length,
        damping_ratio,
        k_factor=1.0,
        solver: SolverSettings = SolverSettings(),
        theta0_deg=(50.0, 80.0),
        n=61,
    ) -> GaitTable:
        th = np.deg2rad(np.linspace(theta0_deg[0], theta0_deg[1], n))
        m = np.full(n, 80.0)
        l0 = np.full(n, float(leg_length))
        k = eq8_leg_stiffness(th, l0, factor=k_factor)  # the 80 kg walker
        g = find_gaits(m, k, l0, leg_damping_coefficient(damping_ratio, k, m), th, energy_per_mass * m, solver)
        return cls(
            th,
            g["apex_height"],
            g["stability_slope"],
            g["step_time"],
            g["status"],
            float(energy_per_mass),
            float(leg_length),
            float(damping_ratio),
            float(k_factor),
            solver,
        )

    @property
    def stable_range(self):
        """(theta0 low, theta0 high) [rad] of the widest run of stable grid points."""
        ok = self.status == 0
        best, cur, start, bs = 0, 0, 0, 0
        for i, v in enumerate(ok):
            if v:
                if cur == 0:
                    start = i
                cur += 1
                if cur > best:
                    best, bs = cur, start
            else:
                cur = 0
        if best < 2:
            return (np.nan, np.nan)
        return (self.theta0[bs], self.theta0[bs + best - 1])

    def theta0_for_frequency(self, f) -> np.ndarray:
        """Angle of attack [rad] whose periodic gait has step frequency f [Hz] (NaN if none).

        Inverts the step frequency over the widest stable, monotonic stretch of the table.
        """
        lo, hi = self.stable_range
        f = np.asarray(f, float)
        if not np.isfinite(lo):
            return np.full(f.shape, np.nan)
        sel = (self.theta0 >= lo) & (self.theta0 <= hi)
        fs = 1.0 / self.step_time[sel]
        ths = self.theta0[sel]
        if not np.all(np.diff(fs) > 0):
            # keep the longest increasing stretch
            inc = np.diff(fs) > 0
            idx = np.flatnonzero(~inc)
            cut = idx[0] + 1 if idx.size else fs.size
            fs, ths = fs[:cut], ths[:cut]
        out = np.interp(f, fs, ths, left=np.nan, right=np.nan)
        return out

    def gaits(self, theta0, check_tol=1e-6) -> dict:
        """Gaits for angles of attack theta0 [rad]: arrays apex_height, apex_speed,
        step_time, step_length, stability_slope, status (0 ok; 1 none; 2 unstable or
        outside the table's stable range) and n_exact (walkers that needed the root finder).
        """
        from scipy.interpolate import CubicSpline

        theta0 = np.asarray(theta0, float)
        n = theta0.size
        lo, hi = self.stable_range
        out = {
            k: np.full(n, np.nan) for k in ("apex_height", "apex_speed", "step_time", "step_length", "stability_slope")
        }
        out["status"] = np.full(n, GAIT_UNSTABLE, int)
        if not np.isfinite(lo) or n == 0:
            out["n_exact"] = 0
            return out
        sel = (self.theta0 >= lo) & (self.theta0 <= hi)
        z_spl = CubicSpline(self.theta0[sel], self.apex_height[sel])
        s_spl = CubicSpline(self.theta0[sel], self.slope[sel])
        inside = np.isfinite(theta0) & (theta0 >= lo) & (theta0 <= hi)
        n_exact = 0
        m = 80.0
        # the walkers' stiffness, damping, interpolated apex height and slope for all of
        # them at once (elementwise: the numbers of the one-walker calls), then the check
        # of every interpolated gait by one step of the apex map (one kernel call for all)
        # and the root finder for those that fail it
        idx = np.flatnonzero(inside)
        ths = theta0[idx]
        ks = np.asarray(eq8_leg_stiffness(ths, self.leg_length, factor=self.k_factor), float)
        cs = np.asarray(leg_damping_coefficient(self.damping_ratio, ks, m), float)
        z0s = z_spl(ths)
        slopes = s_spl(ths)
        e0 = self.energy_per_mass * m
        nq = idx.size
        mo = engine.apex_maps(
            z0s, np.full(nq, m), ks, np.full(nq, self.leg_length), cs, ths, np.full(nq, e0), self.solver
        )
        good = (mo["status"] == 0.0) & (np.abs(mo["apex_height"] - z0s) < check_tol * self.leg_length)
        ok = idx[good]
        out["apex_height"][ok] = z0s[good]
        out["apex_speed"][ok] = mo["start_speed"][good]
        out["step_time"][ok] = mo["step_time"][good]
        out["step_length"][ok] = mo["step_length"][good]
        out["stability_slope"][ok] = slopes[good]
        out["status"][ok] = GAIT_STABLE
        for j in np.flatnonzero(~good):
            q = idx[j]
            params = (m, float(ks[j]), self.leg_length, float(cs[j]), float(ths[j]), e0)
            n_exact += 1
            res = engine.find_gaits(*params, self.solver)[0]
            if res["status"] == GAIT_STABLE:
                for key in ("apex_height", "apex_speed", "step_time", "step_length", "stability_slope"):
                    out[key][q] = res[key]
                out["status"][q] = GAIT_STABLE
            else:
                out["status"][q] = int(res["status"])
        out["n_exact"] = n_exact
        return out
