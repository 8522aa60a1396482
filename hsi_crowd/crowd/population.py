"""The crowd's pedestrians: parameter distributions and population specs (MODEL.md section 8).

A :class:`Population` names one distribution per walker parameter (mass, angle of
attack *or* target pacing frequency, leg stiffness, energy, leg length, leg damping)
and draws :class:`~hsi_crowd.crowd.walkers.Walkers` (plain float64 arrays) for the simulation layer.

Conventions
-----------
* Every distribution draws through its inverse CDF from open-interval uniforms, so each
  parameter consumes exactly ``n`` uniforms whatever its distribution: changing the
  mass distribution of a study does not shift the draws of the other parameters.
* Draw order in :meth:`Population.sample`: mass, theta0 / pacing frequency, leg
  stiffness (scatter or own distribution), energy per mass, leg length, damping ratio.
* Leg stiffness "eq8": paper eq. 8 (Seyfarth et al. 2002) for the 80 kg walker,
  ``k = 1600 / (l0 (1 - sin theta0))`` N/m, scaled by ``m / 80 kg`` so that the
  dimensionless stiffness ``k l0 / (m g)`` stays the paper's; multiplied by a lognormal
  scatter factor of mean 1 and coefficient of variation ``k_leg_scatter_cv``.
* Energy ``E0 = e m`` with ``e`` the energy per unit mass (paper: 820 J / 80 kg).
* Angles are degrees only in the spec (the boundary); samples are radians.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, fields

import numpy as np
from scipy import special, stats

from hsi_crowd.crowd.walkers import Walkers
from hsi_crowd.errors import ParameterError

__all__ = [
    "as_generator",
    "ParameterError",
    "Distribution",
    "Fixed",
    "Normal",
    "LogNormal",
    "Uniform",
    "Truncated",
    "distribution_from_dict",
    "Population",
    "PAPER_PEDESTRIAN_POPULATION",
    "LITERATURE_POPULATION",
    "POPULATION_PRESETS",
    "CalibratedPopulation",
    "MEASURED_FORCE_POPULATION",
    "DLF1_RELATIONS",
    "population_from_dict",
]


def as_generator(seed=None) -> np.random.Generator:
    """A NumPy Generator from an int, a SeedSequence, a Generator (returned as is) or None."""
    if isinstance(seed, np.random.Generator):
        return seed
    if seed is None or isinstance(seed, (np.random.SeedSequence, int, np.integer)):
        if isinstance(seed, bool):
            raise TypeError("seed: bool is not a seed; give an int, SeedSequence or Generator")
        return np.random.default_rng(seed)
    raise TypeError(f"seed = {seed!r}: need int, numpy SeedSequence, Generator or None")


def _open_uniform(rng, n: int) -> np.ndarray:
    """``n`` uniforms strictly inside (0, 1): cell centres of a 2^52 grid (the largest,
    1 - 2^-53, is exact in float64), so no inverse CDF ever sees 0 or 1."""
    n = _check_count(n)
    return (as_generator(rng).integers(0, 2**52, size=n, dtype=np.int64) + 0.5) / 2.0**52


def _check_count(n) -> int:
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 0:
        raise ParameterError("n", f"{n!r} (-): sample size must be an integer >= 0")
    return int(n)


def _finite(name, value, unit="(units of the variable)", low=-math.inf, low_open=False):
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ParameterError(name, f"{value!r} {unit}: must be a real number")
    v = float(value)
    if not math.isfinite(v) or v < low or (low_open and v == low):
        rng = "finite" if low == -math.inf else f"{'>' if low_open else '>='} {low:g}"
        raise ParameterError(name, f"{value!r} {unit}: must be {rng}")
    return v


class Distribution:
    """A scalar distribution: ``sample``, ``ppf``, ``cdf``, ``mean``, ``std``, ``support``."""

    kind = ""  # name in the ``dist`` key of to_dict()

    def ppf(self, u) -> np.ndarray:  # pragma: no cover - interface
        raise NotImplementedError

    def cdf(self, x) -> np.ndarray:  # pragma: no cover - interface
        raise NotImplementedError

    def sample(self, rng, n: int) -> np.ndarray:
        """``n`` independent draws (float64), by inverse CDF of ``n`` open uniforms."""
        return np.asarray(self.ppf(_open_uniform(rng, n)), dtype=np.float64)

    @property
    def support(self) -> tuple[float, float]:  # pragma: no cover - interface
        raise NotImplementedError

    def to_dict(self) -> dict:
        return {"dist": self.kind, **{f.name: getattr(self, f.name) for f in fields(self)}}

    @staticmethod
    def from_dict(d: dict) -> Distribution:
        return distribution_from_dict(d)


@functools.lru_cache(maxsize=256)
def _frozen(dist):
    """``dist.frozen()``, built once per distinct distribution (the distributions are
    frozen dataclasses, equal and hashable by their parameters): freezing a scipy.stats
    distribution builds its docstring, about a millisecond at every draw before."""
    return dist.frozen()


class _Continuous(Distribution):
    """A distribution backed by a frozen ``scipy.stats`` distribution (``frozen()``)."""

    def ppf(self, u):
        return _frozen(self).ppf(u)

    def cdf(self, x):
        return _frozen(self).cdf(x)


@dataclass(frozen=True)
class Fixed(Distribution):
    """Every draw equals ``value``."""

    value: float  # [units of the variable]
    kind = "fixed"

    def __post_init__(self):
        object.__setattr__(self, "value", _finite("value", self.value))

    def ppf(self, u):
        return np.full(np.shape(u), self.value)

    def cdf(self, x):
        return np.where(np.asarray(x, float) >= self.value, 1.0, 0.0)

    mean = property(lambda self: self.value)
    std = property(lambda self: 0.0)
    support = property(lambda self: (self.value, self.value))


@dataclass(frozen=True)
class Normal(_Continuous):
    """Normal (Gaussian) distribution."""

    mean: float  # [units of the variable]
    std: float  # [units of the variable], > 0
    kind = "normal"

    def __post_init__(self):
        object.__setattr__(self, "mean", _finite("mean", self.mean))
        object.__setattr__(self, "std", _finite("std", self.std, low=0.0, low_open=True))

    def frozen(self):
        return stats.norm(self.mean, self.std)

    support = property(lambda self: (-math.inf, math.inf))


@dataclass(frozen=True)
class LogNormal(_Continuous):
    """Lognormal: ``log X ~ Normal(mu, sigma)``.

    Give either ``mean`` and ``std`` of the variable or ``mu`` and ``sigma`` of its
    logarithm; the other pair is computed and all four are stored (if all four are
    given they must agree to 1e-9 relative, which makes ``to_dict`` round trips exact).
    ``sigma^2 = ln(1 + (std/mean)^2)``, ``mu = ln(mean) - sigma^2 / 2``.
    """

    mean: float | None = None  # [units of the variable], > 0
    std: float | None = None  # [units of the variable], > 0
    mu: float | None = None  # [log of the units]
    sigma: float | None = None  # [-], > 0
    kind = "lognormal"

    def __post_init__(self):
        have_m = self.mean is not None or self.std is not None
        have_l = self.mu is not None or self.sigma is not None
        if not (have_m or have_l):
            raise ParameterError("mean", "None: LogNormal needs mean and std, or mu and sigma")
        if have_l:
            mu = _finite("mu", self.mu, "(log units)")
            sigma = _finite("sigma", self.sigma, "(-)", low=0.0, low_open=True)
            mean, std = math.exp(mu + sigma**2 / 2), math.exp(mu + sigma**2 / 2) * math.sqrt(math.expm1(sigma**2))
        if have_m:
            m = _finite("mean", self.mean, low=0.0, low_open=True)
            s = _finite("std", self.std, low=0.0, low_open=True)
            if have_l and not (math.isclose(m, mean, rel_tol=1e-9) and math.isclose(s, std, rel_tol=1e-9)):
                raise ParameterError(
                    "mean",
                    f"{m!r}, std = {s!r}: disagree with mu = {mu!r}, sigma = {sigma!r} (mean {mean!r}, std {std!r})",
                )
            if not have_l:
                sigma = math.sqrt(math.log1p((s / m) ** 2))
                mu = math.log(m) - sigma**2 / 2
            mean, std = m, s
        for k, v in (("mean", mean), ("std", std), ("mu", mu), ("sigma", sigma)):
            object.__setattr__(self, k, float(v))

    def frozen(self):
        return stats.lognorm(s=self.sigma, scale=math.exp(self.mu))

    support = property(lambda self: (0.0, math.inf))


@dataclass(frozen=True)
class Uniform(_Continuous):
    """Uniform on ``[low, high)``."""

    low: float  # [units of the variable]
    high: float  # [units of the variable], > low
    kind = "uniform"

    def __post_init__(self):
        low = _finite("low", self.low)
        high = _finite("high", self.high)
        if not high > low:
            raise ParameterError("high", f"{high!r}: must be > low = {low!r}")
        object.__setattr__(self, "low", low)
        object.__setattr__(self, "high", high)

    def frozen(self):
        return stats.uniform(self.low, self.high - self.low)

    mean = property(lambda self: 0.5 * (self.low + self.high))
    std = property(lambda self: (self.high - self.low) / math.sqrt(12.0))
    support = property(lambda self: (self.low, self.high))


@dataclass(frozen=True)
class Truncated(Distribution):
    """``base`` (Normal, LogNormal or Uniform) conditioned on ``low <= X <= high``.

    Exact: draws are ``base.ppf`` of uniforms spread over ``[F(low), F(high)]`` (in the
    upper tail the survival function is used instead, for precision); no rejection loop.
    """

    base: Distribution
    low: float  # [units of the variable]
    high: float  # [units of the variable], > low
    kind = "truncated"

    def __post_init__(self):
        if not isinstance(self.base, (Normal, LogNormal, Uniform)):
            raise ParameterError("base", f"{self.base!r}: must be a Normal, LogNormal or Uniform")
        low = -math.inf if self.low == -math.inf else _finite("low", self.low)  # infinite ends allowed
        high = math.inf if self.high == math.inf else _finite("high", self.high)
        if not high > low:
            raise ParameterError("high", f"{high!r}: must be > low = {low!r}")
        object.__setattr__(self, "low", float(low))
        object.__setattr__(self, "high", float(high))
        a, b, _ = self._ends()
        if not b - a > 0.0:
            raise ParameterError(
                "low",
                f"{low!r}, high = {high!r}: the interval holds no "
                "probability of the base distribution (in double precision)",
            )

    @functools.lru_cache(maxsize=256)  # noqa: B019 (frozen and hashable: the cache keys on the parameters)
    def _ends(self):
        """The ends as cdf values ``(F(low), F(high), False)``, or, for precision in the upper
        tail, as survival values ``(S(high), S(low), True)``; the truncated mass is their difference."""
        f = _frozen(self.base)
        if float(f.cdf(self.low)) > 0.5:
            return float(f.sf(self.high)), float(f.sf(self.low)), True
        return float(f.cdf(self.low)), float(f.cdf(self.high)), False

    def frozen(self):
        return self.base.frozen()

    def ppf(self, u):
        (a, b, upper), f, u = self._ends(), _frozen(self.base), np.asarray(u, float)
        x = f.isf(b - u * (b - a)) if upper else f.ppf(a + u * (b - a))
        return np.clip(x, self.low, self.high)

    def cdf(self, x):
        (a, b, upper), f = self._ends(), _frozen(self.base)
        x = np.clip(np.asarray(x, float), self.low, self.high)
        return (b - f.sf(x)) / (b - a) if upper else (f.cdf(x) - a) / (b - a)

    def _expect(self, g):  # conditional expectation of g(X) on [low, high], by quadrature
        return float(self.base.frozen().expect(g, lb=self.low, ub=self.high, conditional=True))

    mean = property(lambda self: self._expect(lambda x: x))

    @property
    def std(self):
        m = self.mean
        return math.sqrt(max(self._expect(lambda x: (x - m) ** 2), 0.0))

    support = property(lambda self: (self.low, self.high))

    def to_dict(self) -> dict:
        return {"dist": self.kind, "base": self.base.to_dict(), "low": self.low, "high": self.high}


_DISTS = {c.kind: c for c in (Fixed, Normal, LogNormal, Uniform, Truncated)}


def distribution_from_dict(d) -> Distribution:
    """Inverse of ``Distribution.to_dict``; a bare number means :class:`Fixed`."""
    if isinstance(d, Distribution):
        return d
    if isinstance(d, (int, float)) and not isinstance(d, bool):
        return Fixed(d)
    if not isinstance(d, dict) or "dist" not in d:
        raise ParameterError("dist", f"{d!r}: need a number or a table with a 'dist' key")
    kind, params = d["dist"], {k: v for k, v in d.items() if k != "dist"}
    if kind not in _DISTS:
        raise ParameterError("dist", f"{kind!r}: unknown; allowed {sorted(_DISTS)}")
    cls = _DISTS[kind]
    allowed = {f.name for f in fields(cls)}
    for k in params:
        if k not in allowed:
            raise ParameterError(k, f"{params[k]!r}: unknown parameter of {kind!r}; allowed {sorted(allowed)}")
    if cls is Truncated and "base" in params:
        params["base"] = distribution_from_dict(params["base"])
    missing = [f.name for f in fields(cls) if f.name not in params and cls is not LogNormal]
    if missing:
        raise ParameterError(missing[0], f"missing: {kind!r} needs {sorted(allowed)}")
    return cls(**params)


def _require_support(name, dist, low, high, unit, low_open=True, high_open=False):
    """The support of ``dist`` must lie in the closed interval; an open end may be touched
    only by a continuous distribution (probability zero), not by a Fixed value."""
    if not isinstance(dist, Distribution):
        raise ParameterError(name, f"{dist!r}: must be a Distribution")
    a, b = dist.support
    atom = isinstance(dist, Fixed)
    if a < low or b > high or (atom and ((low_open and a == low) or (high_open and b == high))):
        lo, hi = "(" if low_open else "[", ")" if high_open else "]"
        raise ParameterError(
            name,
            f"{dist!r} with support [{a:g}, {b:g}] {unit}: must lie in "
            f"{lo}{low:g}, {high:g}{hi} (wrap it in Truncated to bound it)",
        )


@dataclass(frozen=True)
class Population:
    """Distributions of the walker parameters of a crowd (MODEL.md sections 2-5, 8).

    Exactly one of ``theta0_deg`` and ``pacing_frequency_hz`` is given. ``k_leg`` is the
    string ``"eq8"`` (tied to theta0 and scaled with mass, times a lognormal scatter of
    mean 1 and coefficient of variation ``k_leg_scatter_cv``) or a distribution in N/m.
    Mass and leg length may be correlated by a Gaussian copula of correlation
    ``rho_mass_leg_length`` (the Pearson correlation of the underlying normal scores).
    """

    mass: Distribution  # [kg] body mass, support within (0, inf)
    theta0_deg: Distribution | None = None  # [deg] angle of attack, support within (0, 90)
    pacing_frequency_hz: Distribution | None = None  # [Hz] target step frequency, support within (0, inf)
    k_leg: str | Distribution = "eq8"  # "eq8" or [N/m] leg stiffness, support within (0, inf)
    k_leg_scatter_cv: float = 0.0  # [-] coefficient of variation of the eq. 8 scatter, >= 0
    energy_per_mass: Distribution = Fixed(10.25)  # [J/kg] E0 / m, support within (0, inf)
    leg_length: Distribution = Fixed(1.0)  # [m] rest leg length l0, support within (0, inf)
    damping_ratio: Distribution = Fixed(0.08)  # [-] leg damping ratio, support within [0, 1)
    rho_mass_leg_length: float = 0.0  # [-] Gaussian-copula correlation of mass and l0, in (-1, 1)

    def __post_init__(self):
        if (self.theta0_deg is None) == (self.pacing_frequency_hz is None):
            raise ParameterError(
                "theta0_deg",
                f"{self.theta0_deg!r}, pacing_frequency_hz = {self.pacing_frequency_hz!r}: give exactly one of the two",
            )
        _require_support("mass", self.mass, 0.0, math.inf, "kg")
        if self.theta0_deg is not None:
            _require_support("theta0_deg", self.theta0_deg, 0.0, 90.0, "deg", high_open=True)
        else:
            _require_support("pacing_frequency_hz", self.pacing_frequency_hz, 0.0, math.inf, "Hz")
        if isinstance(self.k_leg, str):
            if self.k_leg != "eq8":
                raise ParameterError("k_leg", f"{self.k_leg!r}: must be 'eq8' or a distribution [N/m]")
        else:
            _require_support("k_leg", self.k_leg, 0.0, math.inf, "N/m")
        cv = _finite("k_leg_scatter_cv", self.k_leg_scatter_cv, "(-)", low=0.0)
        if cv and self.k_leg != "eq8":
            raise ParameterError("k_leg_scatter_cv", f"{cv!r} (-): only used with k_leg = 'eq8'")
        object.__setattr__(self, "k_leg_scatter_cv", cv)
        _require_support("energy_per_mass", self.energy_per_mass, 0.0, math.inf, "J/kg")
        _require_support("leg_length", self.leg_length, 0.0, math.inf, "m")
        _require_support("damping_ratio", self.damping_ratio, 0.0, 1.0, "(-)", low_open=False, high_open=True)
        rho = _finite("rho_mass_leg_length", self.rho_mass_leg_length, "(-)")
        if not -1.0 < rho < 1.0:
            raise ParameterError("rho_mass_leg_length", f"{rho!r} (-): must lie in (-1, 1)")
        object.__setattr__(self, "rho_mass_leg_length", rho)

    @property
    def frequency_targeted(self) -> bool:
        return self.theta0_deg is None

    def sample(self, rng, n: int) -> Walkers:
        """Draw ``n`` pedestrians; ``rng`` is an int, SeedSequence or Generator.

        Returns their drawn parameters (:class:`~hsi_crowd.crowd.walkers.Walkers`; theta0 NaN where
        frequency-targeted, k_leg NaN where tied to eq. 8 with its scatter factor)."""
        rng, n = as_generator(rng), _check_count(n)
        nan = np.full(n, np.nan)
        u_mass = _open_uniform(rng, n)
        mass = self.mass.ppf(u_mass)
        u_gait = _open_uniform(rng, n)
        if self.theta0_deg is not None:
            theta0, f_target = np.deg2rad(self.theta0_deg.ppf(u_gait)), nan  # degrees -> radians, once
        else:
            theta0, f_target = nan, self.pacing_frequency_hz.ppf(u_gait)
        u_k = _open_uniform(rng, n)
        if self.k_leg == "eq8":
            cv = self.k_leg_scatter_cv
            factor = LogNormal(mean=1.0, std=cv).ppf(u_k) if cv > 0 else np.ones(n)
            k_leg = nan
        else:
            factor, k_leg = nan, self.k_leg.ppf(u_k)
        energy = self.energy_per_mass.ppf(_open_uniform(rng, n)) * mass
        u_leg = _open_uniform(rng, n)
        if self.rho_mass_leg_length != 0.0:  # Gaussian copula on the normal scores
            r = self.rho_mass_leg_length
            u_leg = special.ndtr(r * special.ndtri(u_mass) + math.sqrt(1.0 - r * r) * special.ndtri(u_leg))
        leg = self.leg_length.ppf(u_leg)
        damping = self.damping_ratio.ppf(_open_uniform(rng, n))
        return Walkers(
            mass=mass,
            leg_length=leg,
            damping_ratio=damping,
            theta0=theta0,
            k_leg=k_leg,
            energy=energy,
            k_leg_factor=factor,
            target_frequency=f_target,
        )

    def to_dict(self) -> dict:
        d = {}
        for f in fields(self):
            v = getattr(self, f.name)
            if v is not None:
                d[f.name] = v.to_dict() if isinstance(v, Distribution) else v
        return d

    @classmethod
    def from_dict(cls, d: dict) -> Population:
        names = {f.name for f in fields(cls)}
        for k in d:
            if k not in names:
                raise ParameterError(k, f"{d[k]!r}: unknown Population field; allowed {sorted(names)}")
        kw = {
            k: (
                v
                if k in ("k_leg_scatter_cv", "rho_mass_leg_length") or (k == "k_leg" and isinstance(v, str))
                else distribution_from_dict(v)
            )
            for k, v in d.items()
        }
        return cls(**kw)


#: The paper's single walker (MODEL.md section 7): m_h = 80 kg, theta0 = 66.5 deg,
#: k_leg from eq. 8 (1600 / (1 - sin 66.5 deg) = 19.29 kN/m), E0 = 820 J (10.25 J/kg),
#: l0 = 1 m, body damping ratio 0.08. Every parameter fixed.
PAPER_PEDESTRIAN_POPULATION = Population(
    mass=Fixed(80.0),
    theta0_deg=Fixed(66.5),
    k_leg="eq8",
    k_leg_scatter_cv=0.0,
    energy_per_mass=Fixed(820.0 / 80.0),
    leg_length=Fixed(1.0),
    damping_ratio=Fixed(0.08),
)

#: A published population: body mass lognormal with log-mean 4.28 and log-sd 0.21
#: (mean 73.85 kg, sd 15.68 kg; as used by Caprani's group), pacing frequency normal
#: 1.87 Hz, sd 0.186 Hz (Pachi & Ji 2005, normal walking) truncated to the walking band
#: 1.4-2.4 Hz (-2.5 / +2.85 sd; keeps every walker on a walking, not running, gait);
#: theta0 resolved from the frequency by the gait code, k_leg tied to eq. 8 and scaled
#: with mass, energy 10.25 J/kg (the paper's walker), l0 = 1 m, damping ratio 0.08.
LITERATURE_POPULATION = Population(
    mass=LogNormal(mu=4.28, sigma=0.21),
    pacing_frequency_hz=Truncated(Normal(1.87, 0.186), 1.4, 2.4),
    k_leg="eq8",
    energy_per_mass=Fixed(820.0 / 80.0),
    leg_length=Fixed(1.0),
    damping_ratio=Fixed(0.08),
)


def _young_2001_dlf1(f):
    from hsi_crowd.crowd.measured import young_2001_dlf

    return young_2001_dlf(f, 1)


def _kerr_1998_dlf1(f):
    from hsi_crowd.crowd.measured import kerr_1998_dlf1

    return kerr_1998_dlf1(np.clip(f, 1.0, 2.4))


#: Mean first-harmonic load factor against pacing frequency [Hz] of measured walking
#: (:mod:`hsi_crowd.crowd.measured`): Young (2001), or Kerr (1998) (held at its ends outside 1-2.4 Hz).
DLF1_RELATIONS = {"young2001": _young_2001_dlf1, "kerr1998": _kerr_1998_dlf1}
#: Policies for draws the walker family cannot reach (see CalibratedPopulation).
UNREACHABLE_POLICIES = ("nearest", "reject")


@dataclass(frozen=True)
class CalibratedPopulation:
    """Walkers whose pacing frequency, speed and first load factor are drawn from measured walking.

    Each walker draws a pacing frequency ``f``, a step length ``s`` (its speed is ``f s``,
    so speed and frequency are correlated as measured), and a first-harmonic load factor
    ``DLF1 ~ Normal(mu(f), (cov mu(f))^2)`` truncated to ``dlf1_range``, with ``mu`` a
    measured relation (:data:`DLF1_RELATIONS`); then :func:`hsi_crowd.crowd.calibration.calibrate`
    chooses its angle of attack, leg stiffness and energy so that its periodic gait on
    rigid ground has that frequency, speed and DLF1, where the spring-mass family can
    reach them. Draws it cannot reach within the tolerances (1 % in f, 5 % in speed,
    0.02 in DLF1) are counted; ``unreachable = "nearest"`` walks them on the nearest
    reachable gait (the distance is recorded per walker), ``"reject"`` leaves them out
    like parameter sets without a gait.

    Draw order: mass, pacing frequency, step length, DLF1, leg length (one uniform each
    per walker). Leg damping ratio fixed (the reach table is built for it).
    """

    mass: Distribution = LogNormal(mu=4.28, sigma=0.21)  # [kg]
    pacing_frequency_hz: Distribution = Truncated(Normal(1.87, 0.186), 1.4, 2.4)  # [Hz]
    step_length_m: Distribution = Truncated(Normal(0.71, 0.071), 0.5, 0.95)  # [m]
    dlf1_relation: str = "young2001"  # mean DLF1 against f, a key of DLF1_RELATIONS
    dlf1_cov: float = 0.17  # [-] coefficient of variation of DLF1 around the relation, in [0, 1)
    dlf1_low: float = 0.05  # [-] truncation of the DLF1 draws, 0 < low < high
    dlf1_high: float = 0.9  # [-] (< 2: a larger first harmonic would lift the walker off)
    leg_length: Distribution = Fixed(1.0)  # [m]
    damping_ratio: float = 0.08  # [-] leg damping ratio, in [0, 1)
    unreachable: str = "nearest"  # "nearest" or "reject"
    kind = "calibrated"

    def __post_init__(self):
        _require_support("mass", self.mass, 0.0, math.inf, "kg")
        _require_support("pacing_frequency_hz", self.pacing_frequency_hz, 0.0, 5.0, "Hz")
        _require_support("step_length_m", self.step_length_m, 0.0, 2.0, "m")
        _require_support("leg_length", self.leg_length, 0.0, math.inf, "m")
        if self.dlf1_relation not in DLF1_RELATIONS:
            raise ParameterError("dlf1_relation", f"{self.dlf1_relation!r}: unknown; allowed {sorted(DLF1_RELATIONS)}")
        cov = _finite("dlf1_cov", self.dlf1_cov, "(-)", low=0.0)
        if not cov < 1.0:
            raise ParameterError("dlf1_cov", f"{cov!r} (-): must lie in [0, 1)")
        lo = _finite("dlf1_low", self.dlf1_low, "(-)", low=0.0, low_open=True)
        hi = _finite("dlf1_high", self.dlf1_high, "(-)")
        if not lo < hi < 2.0:
            raise ParameterError(
                "dlf1_high",
                f"{hi!r} (-): need dlf1_low = {lo!r} < dlf1_high < 2 (DLF1 is an "
                "amplitude over the weight; at 2 and above the walker would leave the ground)",
            )
        xi = _finite("damping_ratio", self.damping_ratio, "(-)", low=0.0)
        if not xi < 1.0:
            raise ParameterError("damping_ratio", f"{xi!r} (-): must lie in [0, 1)")
        if self.unreachable not in UNREACHABLE_POLICIES:
            raise ParameterError("unreachable", f"{self.unreachable!r}: must be one of {list(UNREACHABLE_POLICIES)}")
        for k, v in (("dlf1_cov", cov), ("dlf1_low", lo), ("dlf1_high", hi), ("damping_ratio", xi)):
            object.__setattr__(self, k, v)
        mu = DLF1_RELATIONS[self.dlf1_relation](np.array(self.pacing_frequency_hz.support, float))
        if not np.all(np.isfinite(mu)) or np.all(mu <= 0):
            raise ParameterError(
                "pacing_frequency_hz",
                f"{self.pacing_frequency_hz!r}: the {self.dlf1_relation} "
                "relation gives no positive DLF1 over its support",
            )

    frequency_targeted = True

    def sample(self, rng, n: int) -> Walkers:
        """Draw ``n`` walkers' targets; ``rng`` is an int, SeedSequence or Generator.

        Returns :class:`~hsi_crowd.crowd.walkers.Walkers` with mass, leg length, damping ratio and
        the targets (pacing frequency, step length, DLF1); theta0, k_leg and E0 are NaN
        until :func:`hsi_crowd.crowd.calibration.calibrate` finds them."""
        rng, n = as_generator(rng), _check_count(n)
        mass = self.mass.ppf(_open_uniform(rng, n))
        f = self.pacing_frequency_hz.ppf(_open_uniform(rng, n))
        s = self.step_length_m.ppf(_open_uniform(rng, n))
        u = _open_uniform(rng, n)
        mu = DLF1_RELATIONS[self.dlf1_relation](f)
        sd = np.maximum(self.dlf1_cov * mu, 1e-12)
        a = special.ndtr((self.dlf1_low - mu) / sd)
        b = special.ndtr((self.dlf1_high - mu) / sd)
        dlf1 = np.clip(mu + sd * special.ndtri(a + u * (b - a)), self.dlf1_low, self.dlf1_high)
        leg = self.leg_length.ppf(_open_uniform(rng, n))
        return Walkers(
            mass=mass,
            leg_length=leg,
            damping_ratio=np.full(n, self.damping_ratio),
            target_frequency=f,
            target_step_length=s,
            target_dlf1=dlf1,
        )

    def to_dict(self) -> dict:
        d = {"model": self.kind}
        for f in fields(self):
            v = getattr(self, f.name)
            d[f.name] = v.to_dict() if isinstance(v, Distribution) else v
        return d

    @classmethod
    def from_dict(cls, d: dict) -> CalibratedPopulation:
        names = {f.name for f in fields(cls)}
        kw = {}
        for k, v in d.items():
            if k == "model":
                continue
            if k not in names:
                raise ParameterError(k, f"{v!r}: unknown CalibratedPopulation field; allowed {sorted(names)}")
            kw[k] = (
                distribution_from_dict(v) if k in ("mass", "pacing_frequency_hz", "step_length_m", "leg_length") else v
            )
        return cls(**kw)


def population_from_dict(d: dict):
    """A Population or CalibratedPopulation from its ``to_dict()``."""
    if isinstance(d, dict) and d.get("model") == CalibratedPopulation.kind:
        return CalibratedPopulation.from_dict(d)
    return Population.from_dict(d)


#: Walkers calibrated to measured walking forces (CalibratedPopulation's defaults): body
#: mass lognormal (log-mean 4.28, log-sd 0.21: mean 73.85 kg; as LITERATURE_POPULATION);
#: pacing frequency normal 1.87 Hz, sd 0.186 Hz, truncated to 1.4-2.4 Hz, and step length
#: normal 0.71 m, sd 0.071 m, truncated to 0.5-0.95 m (Zivanovic et al. 2007), so speed
#: = f s (mean 1.33 m/s); DLF1 normal around Young's (2001) mean 0.37 (f - 0.95) with a
#: coefficient of variation of 0.17 (with which its 75th percentile is CCIP-016's design
#: value), truncated to 0.05-0.9; l0 = 1 m, leg damping ratio 0.08; unreachable draws on
#: the nearest reachable gait (hsi_crowd.crowd.calibration).
MEASURED_FORCE_POPULATION = CalibratedPopulation()

#: Named populations for study files (``[crowd] population = "paper"``).
POPULATION_PRESETS = {
    "paper": PAPER_PEDESTRIAN_POPULATION,
    "literature": LITERATURE_POPULATION,
    "measured_force": MEASURED_FORCE_POPULATION,
}
