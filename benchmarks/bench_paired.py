"""What the paired force models cost a realization (issue 13: at most 25 % extra).

    python benchmarks/bench_paired.py [--pairs 8] [--study pipelines/study_setra_III.toml]

Runs realizations of the study with and without the paired models (the moving force and
the harmonic load) in ABBA order in one process, the same realization indices on both
sides, so that the host's drift falls on both alike; prints every pair, the median ratio
and its quartiles, the absolute times, and the time of each part (footfalls, the two
load assemblies, the modal integration) of one realization, and the host probe at the
start and end. Also for the calibrated population ("measured_force"), whose walkers'
footfalls come with their calibration.

    python benchmarks/bench_paired.py --ref-tree /tmp/ref_main

(``mkdir /tmp/ref_main && git archive main hsi_crowd | tar -x -C /tmp/ref_main``: the
reference's ``_deck_kernel.py``, ``paired.py``, ``gait.py``, ``engine.py`` and
``population.py``, loaded as modules of their own) instead times the pieces of the paired
models A/B against those reference copies, on the inputs of a real realization of the
study (captured from one call of ``paired_statistics``): milliseconds per call of
``footfall_loads``, ``harmonic_loads``, ``modal_statistics`` (under each model's loads),
``paired_statistics`` whole (the pieces and the Python glue), the footfalls
(``crowd_footfalls``, from the family's table), the gait lookup of the crowd draw
(``GaitTable.gaits``) and whole realizations, ``--pairs`` pairs each in ABBA order in one
process, every pair's ratio ref/new (> 1: new is faster) beside the medians; and checks
that both sides give bitwise the same modal loads, statistics and gaits. (The interacting
kernel is the package's on both sides.)
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import importlib.util
import os
import statistics
import sys
import time

import numpy as np

try:
    import host_probe
except ImportError:  # imported as benchmarks.bench_paired
    from benchmarks import host_probe

from hsi_crowd.simulate.paired import NO_PAIRED_MODELS
from hsi_crowd.study.files import load_study
from hsi_crowd.study.realization import run_realization


def _time(study, index):
    t0 = time.perf_counter()
    run_realization(study, index)
    return time.perf_counter() - t0


def ab(study, pairs):
    without = dataclasses.replace(study, paired=NO_PAIRED_MODELS)
    _time(study, 0), _time(without, 0)  # warm: compile, tables
    rows = []
    for i in range(pairs):
        idx = 1 + i
        if i % 2 == 0:
            b = _time(without, idx)
            a = _time(study, idx)
        else:
            a = _time(study, idx)
            b = _time(without, idx)
        rows.append((idx, a, b))
        print(f"  realization {idx}: with {a:.3f} s, without {b:.3f} s, ratio {a / b:.3f}")
    r = [a / b for _, a, b in rows]
    q = np.quantile(r, [0.25, 0.5, 0.75])
    print(
        f"  median ratio with/without {q[1]:.3f} (quartiles {q[0]:.3f}-{q[2]:.3f}); median times "
        f"{statistics.median(a for _, a, _ in rows):.3f} s / {statistics.median(b for _, _, b in rows):.3f} s"
    )
    return q[1]


def parts(study, index=1):
    """Time of each paired part of one realization (the functions the realization calls)."""
    from hsi_crowd.kernel.engine import run_walkers
    from hsi_crowd.simulate import crowd as CS
    from hsi_crowd.simulate import paired as P
    from hsi_crowd.study.realization import realization_rng

    s = study.solver
    t0 = time.perf_counter()
    d = CS.draw_crowd(study.crowd, solver=s, seed=realization_rng(study, index))
    t1 = time.perf_counter()
    wa = d.accepted_walkers()
    res = run_walkers(wa, study.bridge, study.bridge.span, s, stations=study.stations, record_every=0)
    t2 = time.perf_counter()
    ff = CS.crowd_footfalls(d, study.population, s)
    t3 = time.perf_counter()
    out = {}
    for m in study.paired.models:
        ta = time.perf_counter()
        P.paired_statistics(
            study.bridge,
            wa,
            ff,
            P.PairedModels((m,), study.paired.harmonic_load),
            s,
            study.stations,
            seed=realization_rng(study, index),
            accepted=d.accepted,
            n_samples_min=res.counters.steps,
        )
        out[m] = time.perf_counter() - ta
    print(
        f"  parts of realization {index} ({wa.n} walkers): draw and gaits {t1 - t0:.3f} s, HSI kernel "
        f"{t2 - t1:.3f} s, footfalls {t3 - t2:.3f} s, " + ", ".join(f"{k} {v:.3f} s" for k, v in out.items())
    )


def _load_file(path, prefix):
    """A module from a file copy (a reference kernel: compiled apart from the package's,
    cached beside the file under a name of its own, so that its cache entries load again)."""
    name = prefix + os.path.splitext(os.path.basename(path))[0]
    spec = importlib.util.spec_from_file_location(name, path)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod
    spec.loader.exec_module(mod)
    return mod


_PIECES = ("footfall_loads", "harmonic_loads", "modal_statistics")


def _capture(study, index):
    """The realization's inputs to the paired models and to each deck-kernel call."""
    from hsi_crowd.kernel import engine
    from hsi_crowd.kernel.engine import run_walkers
    from hsi_crowd.simulate import crowd as CS
    from hsi_crowd.study.realization import realization_rng

    s = study.solver
    d = CS.draw_crowd(study.crowd, solver=s, seed=realization_rng(study, index))
    wa = d.accepted_walkers()
    res = run_walkers(wa, study.bridge, study.bridge.span, s, stations=study.stations, record_every=0)
    ff = CS.crowd_footfalls(d, study.population, s)
    args = dict(seed=realization_rng(study, index), accepted=d.accepted, n_samples_min=res.counters.steps)
    calls = []
    real = engine.DKL

    class _Recorder:
        def __getattr__(self, name):
            f = getattr(real, name)
            if name not in _PIECES:
                return f

            def rec(*a):
                calls.append((name, [x.copy() if isinstance(x, np.ndarray) else x for x in a]))
                return f(*a)

            return rec

    engine.DKL = _Recorder()
    try:
        CS.paired_statistics(study.bridge, wa, ff, study.paired, s, study.stations, **args)
    finally:
        engine.DKL = real
    return d, wa, ff, args, calls


def _call(K, name, a):
    """One call of piece ``name`` of kernel module K on fresh copies of the captured inputs."""
    q = a[0].copy()
    rest = list(a[1:])
    out = rest[-2].copy() if name == "modal_statistics" else None
    if out is not None:
        rest[-2] = out
    t0 = time.perf_counter()
    getattr(K, name)(q, *rest)
    dt = time.perf_counter() - t0
    return dt, (out if out is not None else q)


#: the package files a reference tree supplies, as (module, file under the tree)
_REF_FILES = {
    "deck": "hsi_crowd/kernel/_deck_kernel.py",
    "paired": "hsi_crowd/simulate/paired.py",
    "gait": "hsi_crowd/model/gait.py",
    "engine": "hsi_crowd/kernel/engine.py",
    "population": "hsi_crowd/crowd/population.py",
}


class _Side:
    """One side of the A/B: the deck kernel module and the Python functions it is compared
    by (paired models, gait lookup, apex-map wrapper, distributions), as patches of the
    package's objects."""

    def __init__(self, K, patches):
        self.K = K
        self.patches = patches  # [(object, attribute, value)]
        self.get = {(id(o), a): v for o, a, v in patches}

    def value(self, obj, attr):
        return self.get.get((id(obj), attr), getattr(obj, attr))

    @contextlib.contextmanager
    def active(self):
        """Route the package through this side."""
        saved = [(o, a, getattr(o, a)) for o, a, _ in self.patches]
        for o, a, v in self.patches:
            setattr(o, a, v)
        try:
            yield
        finally:
            for o, a, v in saved:
                setattr(o, a, v)


def _sides(tree):
    """The package's side and the reference tree's (file copies loaded apart)."""
    from hsi_crowd.crowd import population as Pop
    from hsi_crowd.kernel import _deck_kernel as DKn
    from hsi_crowd.kernel import engine
    from hsi_crowd.model.gait import GaitTable
    from hsi_crowd.simulate import crowd as CS
    from hsi_crowd.simulate import paired as Pn

    R = {k: _load_file(os.path.join(tree, f), f"ref_{k}_") for k, f in _REF_FILES.items()}

    def patches(K, P, G, E, D):
        return [
            (engine, "DKL", K),
            (CS, "paired_statistics", P.paired_statistics),
            (CS, "footfall_table", P.footfall_table),
            (GaitTable, "gaits", G.GaitTable.gaits),
            (engine, "apex_map", E.apex_map),
            (Pop._Continuous, "ppf", D._Continuous.ppf),
            (Pop._Continuous, "cdf", D._Continuous.cdf),
            (Pop.Truncated, "_ends", D.Truncated._ends),
            (Pop.Truncated, "ppf", D.Truncated.ppf),
            (Pop.Truncated, "cdf", D.Truncated.cdf),
        ]

    from hsi_crowd.model import gait as Gn

    new = _Side(DKn, patches(DKn, Pn, Gn, engine, Pop))
    ref = _Side(R["deck"], patches(R["deck"], R["paired"], R["gait"], R["engine"], R["population"]))
    return ref, new


def pieces(study, tree, pairs, index=1):
    """A/B of the paired models' pieces and of the realization: a reference tree's copies
    of the files against the package's."""
    from hsi_crowd.kernel import _deck_kernel as DKn
    from hsi_crowd.model import gait as Gn
    from hsi_crowd.simulate import crowd as CS
    from hsi_crowd.study.realization import realization_rng, run_realization

    ref, new = _sides(tree)
    d, wa, ff, args, calls = _capture(study, index)
    # the gait lookup of the realization's crowd draw (its table and angles)
    seen = []

    gaits = Gn.GaitTable.gaits

    def spy(table, theta0, check_tol=1e-6):
        seen.append((table, np.array(theta0, float)))
        return gaits(table, theta0, check_tol)

    Gn.GaitTable.gaits = spy
    try:
        CS.draw_crowd(study.crowd, solver=study.solver, seed=realization_rng(study, index))
    finally:
        Gn.GaitTable.gaits = gaits
    # modal_statistics runs on each model's loads (the q each load call left)
    ms = [a for n, a in calls if n == "modal_statistics"]
    loads = [(n, a) for n, a in calls if n != "modal_statistics"]
    cases = []
    for (ln, la), ma in zip(loads, ms):
        _, q = _call(DKn, ln, la)
        cases.append((ln, la))
        cases.append((f"modal_statistics ({ln})", [q, *ma[1:]]))
    same = True
    for name, a in cases:
        fn = name.split()[0]
        same &= bool(np.array_equal(_call(ref.K, fn, a)[1], _call(new.K, fn, a)[1]))
    g_ref, g_new = (S.value(Gn.GaitTable, "gaits")(*seen[0]) if seen else {} for S in (ref, new))
    same_g = all(np.array_equal(g_ref[k], g_new[k], equal_nan=True) for k in g_ref)
    print(
        f"  realization {index}: {wa.n} walkers, {calls[0][1][0].shape[1]} samples, {calls[0][1][0].shape[0]} modes; "
        f"reference and new pieces bitwise equal: {same}, gaits: {same_g}"
    )

    def timed(S, f):
        with S.active():
            t0 = time.perf_counter()
            f()
            return time.perf_counter() - t0

    rows = [(name, (lambda S, i, fn=name.split()[0], a=a: _call(S.K, fn, a)[0])) for name, a in cases]
    rows.append(
        (
            "paired_statistics (both models, glue)",
            lambda S, i: timed(
                S,
                lambda: CS.paired_statistics(study.bridge, wa, ff, study.paired, study.solver, study.stations, **args),
            ),
        )
    )
    rows.append(
        (
            "crowd_footfalls (footfall table)",
            lambda S, i: timed(S, lambda: CS.crowd_footfalls(d, study.population, study.solver)),
        )
    )
    if seen:
        rows.append(
            (
                f"GaitTable.gaits ({seen[0][1].size} walkers)",
                lambda S, i: timed(S, lambda: Gn.GaitTable.gaits(*seen[0])),
            )
        )
    rows.append(("realization (whole)", lambda S, i: timed(S, lambda: run_realization(study, index + 1 + i))))
    for _, f in rows:  # warm: compile both, build the tables
        f(ref, 0), f(new, 0)
    print(f"  {'piece':40s} {'ref ms':>9s} {'new ms':>9s} {'ratio':>7s}   ratios ref/new of the {pairs} ABBA pairs")
    for name, f in rows:
        tr, tn = [], []
        for i in range(pairs):
            if i % 2 == 0:
                tr.append(f(ref, i)), tn.append(f(new, i))
            else:
                tn.append(f(new, i)), tr.append(f(ref, i))
        r = [a / b for a, b in zip(tr, tn)]
        print(
            f"  {name:40s} {1e3 * statistics.median(tr):9.2f} {1e3 * statistics.median(tn):9.2f} "
            f"{statistics.median(r):7.2f}   " + " ".join(f"{x:.2f}" for x in r)
        )


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pairs", type=int, default=8)
    ap.add_argument("--study", default="pipelines/study_setra_III.toml")
    ap.add_argument("--ref-tree", help="folder with a reference copy of the package's files: A/B of the pieces")
    args = ap.parse_args(argv)
    print(host_probe.describe(host_probe.scalar_flops()))
    st = load_study(args.study)
    if args.ref_tree:
        print(f"{st.name}: the paired models' pieces, reference against new, {args.pairs} ABBA pairs:")
        pieces(st, args.ref_tree, args.pairs)
        print(host_probe.describe(host_probe.scalar_flops()))
        return
    print(f"{st.name} (population {type(st.population).__name__}), {args.pairs} ABBA pairs:")
    ab(st, args.pairs)
    parts(st)
    from hsi_crowd.crowd.population import MEASURED_FORCE_POPULATION

    cal = dataclasses.replace(st, population=MEASURED_FORCE_POPULATION)
    print(f"{st.name} with the measured_force population (calibrated walkers), {max(2, args.pairs // 2)} pairs:")
    ab(cal, max(2, args.pairs // 2))
    parts(cal)
    print(host_probe.describe(host_probe.scalar_flops()))


if __name__ == "__main__":
    main()
