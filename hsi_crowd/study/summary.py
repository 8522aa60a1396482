"""Statistics of a Monte Carlo store: moments, quantiles and how well they are known.

Only finished realizations (``done``) with finite values enter a statistic; ``n`` says how
many did. Confidence intervals are bootstrap percentile intervals: resample the ``n``
values with replacement ``n_boot`` times, recompute the statistic, take the
``(1 - ci) / 2`` and ``(1 + ci) / 2`` quantiles of the replicates. Quantiles are NumPy's
default (``method="linear"``). The bootstrap generator is seeded per variable (from its
name) and station from ``seed``, so a summary is reproducible: it does not depend on the
order in which a store lists its variables (zarr v3 does not keep one) nor on which other
variables it holds. Variables are reported in alphabetical order.
"""

from __future__ import annotations

import hashlib
import math
import os
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import xarray as xr

from hsi_crowd.variables import PAIRED_MODEL_NAMES

__all__ = [
    "summarize",
    "bootstrap",
    "convergence_p95",
    "format_summary",
    "statistic_names",
    "paired_models_in",
    "interaction",
    "INTERACTION_VARIABLES",
]

#: Station statistics whose paired ratio HSI / force model :func:`interaction` reports.
INTERACTION_VARIABLES = ("peak_acceleration", "max_1s_rms_acceleration", "rms_acceleration", "peak_displacement")
#: The force models a store can pair with the HSI run (see hsi_crowd.simulate.paired).
_PAIRED = PAIRED_MODEL_NAMES

#: Variables of a store that are bookkeeping, not statistics of the crowd-bridge response.
_NOT_STATISTICS = {"done", "seed_entropy", "spawn_key"}
#: Largest number of resampled values held at once by the bootstrap (memory bound).
_BOOT_BLOCK_VALUES = 4_000_000


def _as_dataset(ds) -> xr.Dataset:
    if isinstance(ds, xr.Dataset):
        return ds
    from hsi_crowd.store.storage import open_store  # a path to a store

    return open_store(ds)


def _finished(ds: xr.Dataset) -> xr.Dataset:
    if "done" in ds:
        return ds.isel(realization=np.flatnonzero(np.asarray(ds["done"].values, dtype=bool)))
    return ds


#: Most threads the statistics of a summary run in.
_MAX_THREADS = 8


def _in_threads(fn, jobs: list) -> list:
    """``[fn(*job) for job in jobs]``, the jobs shared among up to one thread per core.

    The bootstraps' cost is NumPy's partition of the resamples, which runs without the
    GIL, so threads share it out. Every job seeds its own generator, so the results are
    bitwise those of one thread, whatever the thread count and the order jobs finish in.
    """
    workers = min(_MAX_THREADS, os.cpu_count() or 1, len(jobs))
    if workers < 2:
        return [fn(*job) for job in jobs]
    with ThreadPoolExecutor(workers) as pool:
        return list(pool.map(lambda job: fn(*job), jobs))


def statistic_names(ds: xr.Dataset) -> list[str]:
    """Numeric (integer or float) variables of ``ds`` over ``realization``, bookkeeping
    excluded, in alphabetical order."""
    return sorted(
        name
        for name, var in ds.data_vars.items()
        if name not in _NOT_STATISTICS
        and "realization" in var.dims
        and var.dtype.kind in "iuf"
        and "flag_values" not in var.attrs  # categorical (e.g. comfort class), not a statistic
    )


def _name_key(name: str) -> int:
    """A stable integer of a variable's name, for its bootstrap generator's spawn key."""
    return int.from_bytes(hashlib.sha256(name.encode()).digest()[:8], "little")


def bootstrap(
    stat, *samples: np.ndarray, n_boot: int, rng: np.random.Generator, block_values: int = _BOOT_BLOCK_VALUES
) -> np.ndarray:
    """``stat`` of ``n_boot`` resamples (with replacement) of the paired 1-d ``samples``.

    The one bootstrap of the package (summaries, interaction ratios, the assessment's
    characteristic value). Each resample draws one row of ``n`` indices and takes it from
    every sample (paired: the same realizations), so ``stat(*resampled)`` receives arrays
    of shape ``(m, n)`` and reduces along axis 1. The resamples are drawn in blocks of
    about ``block_values`` indices (bounded memory; the blocks are part of the seeded
    stream, so a given block size reproduces its intervals bitwise). Returns an array of
    shape ``(n_boot, ...)``.
    """
    n = samples[0].size
    block = max(1, int(block_values) // max(n, 1))
    parts = []
    for start in range(0, n_boot, block):
        m = min(block, n_boot - start)
        idx = rng.integers(0, n, size=(m, n))
        parts.append(np.asarray(stat(*(s[idx] for s in samples))))
    return np.concatenate(parts, axis=0)


def _stats_1d(x, quantiles, n_boot, ci, rng) -> dict:
    """Statistics of one finite 1-d sample (float64)."""
    q = np.asarray(quantiles, dtype=np.float64)
    n = x.size
    nan_q = {float(p): {"value": math.nan, "low": math.nan, "high": math.nan} for p in q}
    if n == 0:
        return {
            "n": 0,
            "mean": {"value": math.nan, "low": math.nan, "high": math.nan},
            "std": {"value": math.nan, "low": math.nan, "high": math.nan},
            "quantiles": nan_q,
        }
    lo_hi = ((1.0 - ci) / 2.0, (1.0 + ci) / 2.0)

    def all_stats(samples):  # (m, n) -> (m, 2 + len(q)): mean, std, quantiles
        mean = samples.mean(axis=1)
        std = samples.std(axis=1, ddof=1) if n > 1 else np.full(samples.shape[0], np.nan)
        qs = np.quantile(samples, q, axis=1).T
        return np.column_stack([mean, std, qs])

    point = all_stats(x[None, :])[0]
    if n_boot > 0 and n > 1:
        reps = bootstrap(all_stats, x, n_boot=n_boot, rng=rng)
        low, high = np.quantile(reps, lo_hi, axis=0)
    else:
        low = high = np.full(point.shape, np.nan)

    def entry(k):
        return {"value": float(point[k]), "low": float(low[k]), "high": float(high[k])}

    return {
        "n": int(n),
        "mean": entry(0),
        "std": entry(1),
        "quantiles": {float(p): entry(2 + k) for k, p in enumerate(q)},
    }


def paired_models_in(ds) -> tuple:
    """The paired force models whose statistics a store holds (none for a store made
    without them, or before they existed)."""
    return tuple(m for m in _PAIRED if f"peak_acceleration_{m}" in ds)


def _ratio_stat(h, m, stat, n_boot, ci, rng):
    """``stat(h) / stat(m)`` of paired samples with a paired bootstrap interval."""
    point = float(stat(h[None, :])[0] / stat(m[None, :])[0])
    low = high = math.nan
    n = h.size
    if n_boot > 0 and n > 1:
        reps = bootstrap(lambda hh, mm: stat(hh) / stat(mm), h, m, n_boot=n_boot, rng=rng)
        low, high = np.quantile(reps, ((1.0 - ci) / 2.0, (1.0 + ci) / 2.0))
    return {"value": point, "low": float(low), "high": float(high)}


def interaction(
    ds,
    quantiles=(0.05, 0.5, 0.95),
    n_boot: int = 1000,
    seed: int = 0,
    ci: float = 0.95,
    variables=INTERACTION_VARIABLES,
) -> dict:
    """The interaction effect: the HSI response over each paired force model's, realization
    by realization (the same crowd in both).

    For every paired model of the store, variable and station, over the finished
    realizations where both values are finite and the model's is > 0: the paired ratio
    ``r = HSI / model`` (its mean, standard deviation and ``quantiles``, with bootstrap
    intervals over the realizations), and two ratios of the distributions with paired
    bootstrap intervals (the realizations resampled together): ``ratio_of_means``
    (``mean(HSI) / mean(model)``) and ``ratio_of_q95`` (95th percentile over 95th
    percentile: the characteristic values' ratio). Below 1 the interacting walkers shake
    the deck less than the force model says.

    Returns
    -------
    dict
        ``{model: {variable: {"units": "1", "long_name", "stats": [per station: {"station",
        "n", "mean", "std", "quantiles", "ratio_of_means", "ratio_of_q95"}]}}}``, statistics
        as in :func:`summarize`; empty for a store without paired models.
    """
    ds = _as_dataset(ds)
    fin = _finished(ds)

    def ratios(h, m, rng):  # one station's entry; its generator used in this order
        entry = _stats_1d(h / m if h.size else h, quantiles, n_boot, ci, rng)
        if h.size:
            entry["ratio_of_means"] = _ratio_stat(h, m, lambda x: x.mean(axis=1), n_boot, ci, rng)
            entry["ratio_of_q95"] = _ratio_stat(h, m, lambda x: np.quantile(x, 0.95, axis=1), n_boot, ci, rng)
        else:
            nan = {"value": math.nan, "low": math.nan, "high": math.nan}
            entry["ratio_of_means"] = dict(nan)
            entry["ratio_of_q95"] = dict(nan)
        return entry

    out = {}
    jobs, places = [], []  # every station's inputs, and where its entry goes
    for model in paired_models_in(fin):
        per = {}
        for name in variables:
            other = f"{name}_{model}"
            if name not in fin or other not in fin:
                continue
            stations = fin["station"].values if "station" in fin[name].dims else [None]
            shape = (fin.sizes["realization"], len(stations))
            h_all = np.asarray(fin[name].transpose("realization", ...).values, float).reshape(shape)
            m_all = np.asarray(fin[other].transpose("realization", ...).values, float).reshape(shape)
            for j, position in enumerate(stations):
                h, m = h_all[:, j], m_all[:, j]
                ok = np.isfinite(h) & np.isfinite(m) & (m > 0)
                key = _name_key(f"interaction:{model}:{name}")
                rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(key, j)))
                jobs.append((h[ok], m[ok], rng))
                places.append((model, name, None if position is None else float(position)))
            per[name] = {
                "units": "1",
                "long_name": f"{fin[name].attrs.get('long_name', name)}: HSI over {model}",
                "stats": [],
            }
        out[model] = per
    for (model, name, position), entry in zip(places, _in_threads(ratios, jobs)):
        out[model][name]["stats"].append({"station": position, **entry})
    return out


def summarize(ds, *, quantiles=(0.5, 0.9, 0.95, 0.99), n_boot: int = 1000, seed: int = 0, ci: float = 0.95) -> dict:
    """Mean, standard deviation and quantiles, with bootstrap confidence intervals.

    Parameters
    ----------
    ds : xarray.Dataset or path
        A study store (see :mod:`hsi_crowd.store.storage`); only ``done`` realizations count.
    quantiles : sequence of float
        Probabilities in [0, 1].
    n_boot : int
        Bootstrap resamples for the intervals (0: no intervals, NaN bounds).
    seed : int
        Seed of the bootstrap generators.
    ci : float
        Confidence level of the intervals, in (0, 1).

    Returns
    -------
    dict
        ``{"n_realizations", "n_finished", "quantiles", "ci", "n_boot", "seed", "variables",
        "interaction"}``;
        ``variables[name]`` holds ``units``, ``long_name``, ``dims`` and ``stats``: a list with
        one entry per station (per-station variables) or a single entry, each
        ``{"station": position in m or None, "n", "mean", "std", "quantiles": {p: ...}}``,
        where every statistic is ``{"value", "low", "high"}`` (floats). ``interaction``:
        the paired ratios HSI / force model of :func:`interaction` (with quantiles 0.05,
        0.5, 0.95), empty for a store without paired models.
    """
    ds = _as_dataset(ds)
    if not 0.0 < ci < 1.0:
        raise ValueError(f"ci = {ci!r}: confidence level must lie in (0, 1)")
    quantiles = tuple(float(p) for p in quantiles)
    if any(not 0.0 <= p <= 1.0 for p in quantiles):
        raise ValueError(f"quantiles = {quantiles!r}: probabilities must lie in [0, 1]")
    n_total = ds.sizes.get("realization", 0)
    # (read into memory once: the interaction ratios read the same variables again)
    fin = _finished(ds).load()
    out = {
        "n_realizations": int(n_total),
        "n_finished": int(fin.sizes.get("realization", 0)),
        "quantiles": quantiles,
        "ci": float(ci),
        "n_boot": int(n_boot),
        "seed": int(seed),
        "variables": {},
    }
    jobs, places = [], []  # every station's sample and generator, and where its entry goes
    for name in statistic_names(fin):
        var = fin[name]
        other = [d for d in var.dims if d != "realization"]
        values = np.asarray(var.transpose("realization", *other).values, dtype=np.float64)
        values = values.reshape(values.shape[0], -1)
        has_station = other == ["station"]
        stations = fin["station"].values if has_station else [None]
        for j, position in enumerate(stations):
            x = values[:, j]
            rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(_name_key(name), j)))
            jobs.append((x[np.isfinite(x)], rng))
            places.append((name, None if position is None else float(position)))
        out["variables"][name] = {
            "units": var.attrs.get("units", ""),
            "long_name": var.attrs.get("long_name", name),
            "dims": tuple(other),
            "stats": [],
        }
    entries = _in_threads(lambda x, rng: _stats_1d(x, quantiles, n_boot, ci, rng), jobs)
    for (name, position), entry in zip(places, entries):
        out["variables"][name]["stats"].append({"station": position, **entry})
    out["interaction"] = interaction(fin, n_boot=n_boot, seed=seed, ci=ci)
    return out


def convergence_p95(
    ds,
    var: str,
    station: int = 0,
    *,
    q: float = 0.95,
    n_points: int = 40,
    n_boot: int = 200,
    seed: int = 0,
    ci: float = 0.95,
    n_min: int = 10,
) -> xr.Dataset:
    """Running estimate of the ``q`` quantile (95th percentile) against the number of realizations.

    The finished, finite realizations are taken in index order (so the curve does not
    depend on the order in which they completed); at ``n_points`` sample sizes spaced
    geometrically from ``n_min`` to all of them, the quantile of the first ``n`` values is
    given with a bootstrap percentile band at level ``ci``.

    Parameters
    ----------
    ds : xarray.Dataset or path
        A study store; only ``done`` realizations count.
    var : str
        Variable name, e.g. ``"peak_acceleration"``.
    station : int
        Position *index* along ``station`` (ignored for variables without that dim).
    q : float
        Probability of the quantile (0.95: the 95th percentile).
    n_points, n_min : int
        Number of sample sizes evaluated, and the smallest.
    n_boot, seed, ci : int, int, float
        Bootstrap resamples per sample size, their seed and the band's confidence level.

    Returns
    -------
    xarray.Dataset
        Over dim ``n`` (number of realizations): ``estimate``, ``low``, ``high`` in the
        units of ``var``.
    """
    ds = _as_dataset(ds)
    fin = _finished(ds)
    da = fin[var]
    station_pos = None
    if "station" in da.dims:
        da = da.isel(station=station)
        station_pos = float(fin["station"].values[station])
    x = np.asarray(da.values, dtype=np.float64)
    x = x[np.isfinite(x)]
    total = x.size
    if total == 0:
        raise ValueError(f"{var!r}: no finished finite realizations")
    sizes = np.unique(np.geomspace(min(n_min, total), total, num=max(2, n_points)).round().astype(np.int64))
    rng = np.random.default_rng(np.random.SeedSequence(seed))
    estimate = np.empty(sizes.size)
    low = np.full(sizes.size, np.nan)
    high = np.full(sizes.size, np.nan)
    lo_hi = ((1.0 - ci) / 2.0, (1.0 + ci) / 2.0)
    for i, n in enumerate(sizes):
        sample = x[:n]
        estimate[i] = np.quantile(sample, q)
        if n > 1 and n_boot > 0:
            reps = bootstrap(lambda s: np.quantile(s, q, axis=1), sample, n_boot=n_boot, rng=rng)
            low[i], high[i] = np.quantile(reps, lo_hi)
    attrs = {"units": fin[var].attrs.get("units", ""), "long_name": fin[var].attrs.get("long_name", var)}
    long = attrs["long_name"]
    return xr.Dataset(
        {
            "estimate": ("n", estimate, {**attrs, "long_name": f"{q:g} quantile of {long}"}),
            "low": ("n", low, {**attrs, "long_name": f"lower {ci:g} bootstrap bound of the {q:g} quantile"}),
            "high": ("n", high, {**attrs, "long_name": f"upper {ci:g} bootstrap bound of the {q:g} quantile"}),
        },
        coords={"n": ("n", sizes, {"units": "1", "long_name": "number of realizations"})},
        attrs={
            "variable": var,
            "quantile": q,
            "ci": ci,
            "n_boot": n_boot,
            **({"station": station_pos} if station_pos is not None else {}),
        },
    )


def _fmt(x) -> str:
    return "nan" if x is None or not np.isfinite(x) else f"{x:.4g}"


#: Width of the default summary table [characters]: it fits a 100-column terminal.
TABLE_WIDTH = 100
#: The statistics of the default table (all of them with ``wide=True`` or in JSON).
KEY_QUANTILE = 0.95


def _fmt3(x) -> str:
    return "nan" if x is None or not np.isfinite(x) else f"{x:.3g}"


def _interval(stat) -> str:
    return f"{_fmt3(stat['value'])} [{_fmt3(stat['low'])}, {_fmt3(stat['high'])}]"


def _table(header, rows) -> list:
    widths = [max(len(r[i]) for r in [header] + rows) for i in range(len(header))]
    return [
        "  ".join(c.ljust(w) for c, w in zip(r, widths)).rstrip() for r in [header, ["-" * w for w in widths]] + rows
    ]


def format_summary(summary: dict, *, wide: bool = False) -> str:
    """A plain-text table of :func:`summarize`'s result, one row per variable and station.

    By default the key statistics, the mean and the 95th percentile with their bootstrap
    intervals (3 significant digits), of the HSI variables, within :data:`TABLE_WIDTH`
    columns, and the interaction effect (HSI / force model) if the store has paired
    models. ``wide=True``: every statistic of every variable (about 250 columns).
    """
    if wide:
        return _format_wide(summary)
    qs = summary["quantiles"]
    level = f"{summary['ci']:.0%}"
    q = KEY_QUANTILE if KEY_QUANTILE in qs else qs[-1]
    inter = summary.get("interaction") or {}
    models = tuple(inter)
    n_fin = summary["n_finished"]
    rows, hidden = [], 0
    for name, info in summary["variables"].items():
        if any(name.endswith("_" + m) for m in models):  # under a paired model: compared below as ratios
            hidden += 1
            continue
        for s in info["stats"]:
            rows.append(
                [
                    name,
                    "" if s["station"] is None else f"{s['station']:g}",
                    info["units"],
                    str(s["n"]),
                    _interval(s["mean"]),
                    _interval(s["quantiles"][q]),
                ]
            )
    header = ["variable", "at [m]", "units", "n", "mean", f"q{q * 100:g}"]
    if all(r[3] == str(n_fin) for r in rows):  # n in the title line instead
        header.pop(3)
        rows = [r[:3] + r[4:] for r in rows]
    lines = [
        f"{n_fin} of {summary['n_realizations']} realizations finished; value [{level} bootstrap interval, "
        f"{summary['n_boot']} resamples]",
        "mean and 95th percentile; "
        + (f"the {hidden} force-model variables and " if hidden else "")
        + "every statistic: --wide or --json",
    ]
    lines += _table(header, rows)
    if inter:
        lines += [
            "",
            f"interaction effect, HSI / force model per realization (same crowd); value [{level} bootstrap interval]",
        ]
        head, irows = ["model", "variable", "at [m]", "n", "mean ratio", "ratio of q95"], []
        for model, per in inter.items():
            for name, info in per.items():
                for s in info["stats"]:
                    irows.append(
                        [
                            model,
                            name,
                            "" if s["station"] is None else f"{s['station']:g}",
                            str(s["n"]),
                            _interval(s["mean"]),
                            _interval(s["ratio_of_q95"]),
                        ]
                    )
        if all(r[3] == str(n_fin) for r in irows):
            head.pop(3)
            irows = [r[:3] + r[4:] for r in irows]
        lines += _table(head, irows)
    return "\n".join(lines)


def _format_wide(summary: dict) -> str:
    """Every statistic of every variable: about 250 columns (``--wide``)."""
    qs = summary["quantiles"]
    level = f"{summary['ci']:.0%}"
    header = ["variable", "station [m]", "units", "n", "mean", "std"] + [f"q{p * 100:g}" for p in qs]
    rows = []
    for name, info in summary["variables"].items():
        for s in info["stats"]:
            cells = [name, "" if s["station"] is None else f"{s['station']:g}", info["units"], str(s["n"])]
            for stat in [s["mean"], s["std"]] + [s["quantiles"][p] for p in qs]:
                cells.append(f"{_fmt(stat['value'])} [{_fmt(stat['low'])}, {_fmt(stat['high'])}]")
            rows.append(cells)
    widths = [max(len(r[i]) for r in [header] + rows) for i in range(len(header))]
    lines = [
        f"{summary['n_finished']} of {summary['n_realizations']} realizations finished; "
        f"value [{level} bootstrap interval, {summary['n_boot']} resamples]",
        "  ".join(h.ljust(w) for h, w in zip(header, widths)),
        "  ".join("-" * w for w in widths),
    ]
    lines += ["  ".join(c.ljust(w) for c, w in zip(r, widths)) for r in rows]
    inter = summary.get("interaction") or {}
    if inter:
        lines += [
            "",
            f"interaction effect: HSI / force model, realization by realization (same crowd); "
            f"value [{level} bootstrap interval]",
        ]
        head = ["model", "variable", "station [m]", "n", "mean ratio", "median ratio", "ratio of means", "ratio of q95"]
        rows = []
        for model, per in inter.items():
            for name, info in per.items():
                for s in info["stats"]:
                    med = s["quantiles"].get(0.5, {"value": math.nan, "low": math.nan, "high": math.nan})
                    cells = [model, name, "" if s["station"] is None else f"{s['station']:g}", str(s["n"])]
                    for stat in (s["mean"], med, s["ratio_of_means"], s["ratio_of_q95"]):
                        cells.append(f"{_fmt(stat['value'])} [{_fmt(stat['low'])}, {_fmt(stat['high'])}]")
                    rows.append(cells)
        widths = [max(len(r[i]) for r in [head] + rows) for i in range(len(head))]
        lines += ["  ".join(h.ljust(w) for h, w in zip(head, widths)), "  ".join("-" * w for w in widths)]
        lines += ["  ".join(c.ljust(w) for c, w in zip(r, widths)) for r in rows]
    return "\n".join(lines)
