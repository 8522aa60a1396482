"""Statistics of a store against a distribution whose quantiles are known in closed form.

The samples are standard exponential, X ~ Exp(1): quantile x_p = -ln(1 - p), mean 1,
standard deviation 1, density at the quantile f(x_p) = 1 - p. Asymptotically the sample
p-quantile has standard error sqrt(p (1 - p) / n) / f(x_p) = sqrt(p / ((1 - p) n)) and the
sample mean 1 / sqrt(n); these set the bands below.
"""

import math

import numpy as np
import pytest
import xarray as xr

from hsi_crowd.plotting import plot_convergence
from hsi_crowd.study.summary import convergence_p95, format_summary, summarize

QUANTILES = (0.5, 0.9, 0.95)


def exp_dataset(n, seed=12345, n_unfinished=0, n_nan=0):
    """A store-like dataset: ``x`` per realization, ``y`` per station (station 1 = 3 x)."""
    rng = np.random.default_rng(seed)
    x = rng.exponential(1.0, size=n + n_unfinished)
    y = np.column_stack([rng.exponential(1.0, size=n + n_unfinished), 3.0 * x])
    y[:n_nan, 0] = np.nan
    done = np.r_[np.ones(n, bool), np.zeros(n_unfinished, bool)]
    x[n:] = 1e9  # values of unfinished realizations must never count
    return xr.Dataset(
        {
            "x": ("realization", x, {"units": "m s-2", "long_name": "peak acceleration"}),
            "y": (("realization", "station"), y, {"units": "m", "long_name": "peak displacement"}),
            "done": ("realization", done, {"units": "1", "long_name": "done"}),
            "spawn_key": ("realization", np.arange(done.size), {"units": "1", "long_name": "spawn key"}),
        },
        coords={"realization": np.arange(done.size), "station": ("station", [0.0, 25.0], {"units": "m"})},
    )


def test_quantiles_and_intervals_of_a_known_distribution():
    n = 4000
    s = summarize(exp_dataset(n), quantiles=QUANTILES, n_boot=500, seed=1)
    assert set(s["variables"]) == {"x", "y"}  # bookkeeping is not a statistic
    st = s["variables"]["x"]["stats"][0]
    assert st["n"] == n and st["station"] is None
    # estimates within 4 asymptotic standard errors (a false alarm has probability < 1e-4)
    assert abs(st["mean"]["value"] - 1.0) < 4 / math.sqrt(n)
    assert abs(st["std"]["value"] - 1.0) < 4 * math.sqrt(8 / n)  # var(s) ~ (mu4 - sigma^4)/(4n), mu4 = 9
    for p in QUANTILES:
        q = st["quantiles"][p]
        true, se = -math.log(1 - p), math.sqrt(p / ((1 - p) * n))
        assert abs(q["value"] - true) < 4 * se, p
        # with this fixed seed the 95 % intervals cover the true values
        assert q["low"] <= true <= q["high"], p
        # the bootstrap half-width matches the asymptotic 1.96 se within 40 % (over 20 data
        # seeds the worst deviation seen was 38 %: a quantile's bootstrap is coarse)
        half = (q["high"] - q["low"]) / 2
        assert half == pytest.approx(1.96 * se, rel=0.4), p
    assert st["mean"]["low"] <= 1.0 <= st["mean"]["high"]
    assert (st["mean"]["high"] - st["mean"]["low"]) / 2 == pytest.approx(1.96 / math.sqrt(n), rel=0.15)


def test_intervals_shrink_like_one_over_sqrt_n():
    # Interval width against n on a log-log scale, n from 125 to 8000: slope -1/2. Over
    # data seeds the fitted slope scattered by about 0.03 for the mean and 0.1 for the
    # 95th percentile (its interval depends on the few largest values), hence the bands.
    ns = np.array([125, 500, 2000, 8000])
    widths = []
    for n in ns:
        st = summarize(exp_dataset(int(n), seed=int(n)), quantiles=(0.95,), n_boot=400, seed=2)
        st = st["variables"]["x"]["stats"][0]
        widths.append(
            [st["mean"]["high"] - st["mean"]["low"], st["quantiles"][0.95]["high"] - st["quantiles"][0.95]["low"]]
        )
    widths = np.array(widths)
    slope_mean = np.polyfit(np.log(ns), np.log(widths[:, 0]), 1)[0]
    slope_q95 = np.polyfit(np.log(ns), np.log(widths[:, 1]), 1)[0]
    assert -0.6 < slope_mean < -0.4, slope_mean
    assert -0.75 < slope_q95 < -0.3, slope_q95
    assert np.all(np.diff(widths[:, 0]) < 0) and np.all(np.diff(widths[:, 1]) < 0)


def test_only_finished_finite_values_count():
    s = summarize(exp_dataset(300, n_unfinished=20, n_nan=7), quantiles=(0.5,), n_boot=50)
    assert s["n_realizations"] == 320 and s["n_finished"] == 300
    x = s["variables"]["x"]["stats"][0]
    assert x["n"] == 300 and x["mean"]["value"] < 10  # the 1e9 of unfinished ones are out
    y0, y1 = s["variables"]["y"]["stats"]
    assert (y0["station"], y1["station"]) == (0.0, 25.0)
    assert (y0["n"], y1["n"]) == (293, 300)
    # station 1 holds 3 x: every statistic scales by 3 exactly (the same rows are used)
    assert y1["quantiles"][0.5]["value"] == pytest.approx(3 * x["quantiles"][0.5]["value"], rel=1e-12)
    assert s["variables"]["y"]["units"] == "m"


def test_reproducible_and_formatted():
    ds = exp_dataset(200)
    a, b = summarize(ds, n_boot=100, seed=3), summarize(ds, n_boot=100, seed=3)
    assert a == b
    text = format_summary(a, wide=True)
    assert "peak" not in text.splitlines()[0]
    for word in ("x", "y", "m s-2", "q95", "q99", "200 of 200"):
        assert word in text
    assert len(text.splitlines()) == 3 + 1 + 2  # title, header, rule; x; y at two stations
    short = format_summary(a)  # the default: mean and q95 with their intervals, within 100 columns
    for word in ("x", "y", "m s-2", "mean", "q95", "200 of 200", "--wide"):
        assert word in short
    assert "q99" not in short and "q50" not in short
    assert len(short.splitlines()) == 4 + 1 + 2  # title, what is shown, header, rule; x; y at two stations
    assert max(map(len, short.splitlines())) <= 100


def test_convergence_of_p95():
    ds = exp_dataset(2000)
    conv = convergence_p95(ds, "y", station=1, n_boot=200, seed=4)
    n = conv["n"].values
    assert n[0] == 10 and n[-1] == 2000 and np.all(np.diff(n) > 0)
    assert conv["estimate"].values[-1] == np.quantile(ds.y.values[:, 1], 0.95)
    width = conv["high"].values - conv["low"].values
    assert width[-1] < width[0] / 5  # 200 times the realizations: about sqrt(200) = 14 times narrower
    assert conv.estimate.attrs["units"] == "m" and conv.attrs["station"] == 25.0


def test_plot_convergence_returns_axes():
    matplotlib = pytest.importorskip("matplotlib")
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ax = plot_convergence(exp_dataset(300), "x", n_boot=50)
    assert ax.get_xscale() == "log" and "m s-2" in ax.get_ylabel()
    fig, ax2 = plt.subplots()
    assert plot_convergence(exp_dataset(300), "y", ax=ax2, station=1, n_boot=50) is ax2
    plt.close("all")


def test_summary_does_not_depend_on_the_order_of_the_variables():
    # zarr v3 lists a group's arrays in no fixed order, so two runs of the same study could
    # list them differently: each variable's bootstrap is seeded from its own name
    ds = exp_dataset(300)
    ds["w"] = ("realization", np.sqrt(ds["x"].values), {"units": "m", "long_name": "w"})
    reordered = ds[["w", "y", "done", "x", "spawn_key"]]
    a = summarize(ds, quantiles=QUANTILES, n_boot=200, seed=3)
    b = summarize(reordered, quantiles=QUANTILES, n_boot=200, seed=3)
    assert list(a["variables"]) == list(b["variables"]) == ["w", "x", "y"]
    assert a == b
    # and a variable's intervals do not change when another variable is added
    c = summarize(ds.drop_vars("w"), quantiles=QUANTILES, n_boot=200, seed=3)
    assert c["variables"]["x"] == a["variables"]["x"]


def test_summary_is_the_same_in_one_thread_and_in_several(monkeypatch):
    """The stations' bootstraps run in threads; each seeds its own generator, so the summary,
    the interaction ratios included, is bitwise what one thread gives (a generator shared
    between stations, or results put back in the order threads finish, would differ)."""
    import json

    from hsi_crowd.study import summary as S
    from hsi_crowd.variables import PAIRED_MODEL_NAMES

    ds = exp_dataset(600, n_nan=7)
    rng = np.random.default_rng(7)
    a = rng.exponential(1.0, size=(600, 2))
    ds["peak_acceleration"] = (("realization", "station"), a, {"units": "m s-2", "long_name": "peak acceleration"})
    for k, model in enumerate(PAIRED_MODEL_NAMES):
        b = a * (1.2 + 0.1 * k) + 0.1 * rng.random((600, 2))
        ds[f"peak_acceleration_{model}"] = (("realization", "station"), b)
    many = S.summarize(ds, n_boot=300, seed=3)
    monkeypatch.setattr(S, "_MAX_THREADS", 1)
    one = S.summarize(ds, n_boot=300, seed=3)
    assert set(many["interaction"]) == set(PAIRED_MODEL_NAMES)
    assert json.dumps(many, sort_keys=True, default=str) == json.dumps(one, sort_keys=True, default=str)
