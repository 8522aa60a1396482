"""Whole Sétra III realizations from two source trees, in alternating processes (issue 15).

    python benchmarks/bench_trees.py TREE_A TREE_B [--pairs 3] [--runs 6]

A tree is a folder holding a ``hsi_crowd`` package (a checkout, or
``git worktree add --detach /tmp/ref 7058c9c``); both the current layout and the flat one
before issue 16 (``hsi_crowd.realization``) are understood. Each sample is a fresh process
with ``PYTHONPATH=TREE`` and a numba cache of its own per tree (warmed by a first
realization, not timed) that times realizations 1..``--runs`` of
``pipelines/study_setra_III.toml`` and reports their median. Samples run in ABBA order
(A, B, B, A, ...) so that the host's drift (up to 2x over minutes) falls on both alike.
Prints every sample, the median time of each tree, and the median of the per-pair ratios
A/B (> 1: B is faster) with their range. Whole realizations: crowd draw, gaits, the
interaction run, the paired force models and the statistics.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
STUDY = os.path.join(os.path.dirname(HERE), "pipelines", "study_setra_III.toml")

CHILD = r"""
import json, statistics, sys, time
try:
    from hsi_crowd.study.files import load_study
    from hsi_crowd.study.realization import run_realization
except ImportError:  # the flat layout before issue 16
    from hsi_crowd.study import load_study
    from hsi_crowd.realization import run_realization
study = load_study(sys.argv[1])
runs = int(sys.argv[2])
run_realization(study, 0)  # compile or load the cache; not timed
ts = []
for i in range(1, runs + 1):
    t0 = time.perf_counter()
    run_realization(study, i)
    ts.append(time.perf_counter() - t0)
print(json.dumps({"median": statistics.median(ts), "times": ts}))
"""


def sample(tree, runs, cache):
    env = dict(os.environ, PYTHONPATH=os.path.abspath(tree), NUMBA_CACHE_DIR=cache, HSI_CROWD_CACHE_DIR=cache)
    env.setdefault("MPLBACKEND", "Agg")
    out = subprocess.run(
        [sys.executable, "-c", CHILD, STUDY, str(runs)], env=env, capture_output=True, text=True, cwd="/", check=True
    )
    return json.loads(out.stdout.strip().splitlines()[-1])["median"]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("tree_a")
    ap.add_argument("tree_b")
    ap.add_argument("--pairs", type=int, default=3, help="ABBA pairs (each pair: one sample of A, one of B)")
    ap.add_argument("--runs", type=int, default=6, help="timed realizations per sample")
    ap.add_argument("--cache", default=os.path.join(os.path.expanduser("~"), ".cache", "hsi_crowd_bench_trees"))
    args = ap.parse_args()
    caches = {t: os.path.join(args.cache, t.strip("/").replace("/", "+")) for t in (args.tree_a, args.tree_b)}
    for t in (args.tree_a, args.tree_b):
        # one untimed sample per tree first: it compiles the tree's kernels into its cache
        # (a process that compiled them also runs its first realizations slower)
        print(f"warm-up {t}: {sample(t, 1, caches[t]):.4f} s (not counted)", flush=True)
    times = {args.tree_a: [], args.tree_b: []}
    ratios = []
    for p in range(args.pairs):
        order = (args.tree_a, args.tree_b) if p % 2 == 0 else (args.tree_b, args.tree_a)
        got = {}
        for t in order:
            got[t] = sample(t, args.runs, caches[t])
            times[t].append(got[t])
            print(f"pair {p + 1}: {t}: {got[t]:.4f} s", flush=True)
        ratios.append(got[args.tree_a] / got[args.tree_b])
    ma = statistics.median(times[args.tree_a])
    mb = statistics.median(times[args.tree_b])
    print(f"A {args.tree_a}: median {ma:.4f} s per realization")
    print(f"B {args.tree_b}: median {mb:.4f} s per realization")
    print(
        f"A/B time ratio (speed-up of B): median {statistics.median(ratios):.3f} "
        f"(pairs {min(ratios):.3f}-{max(ratios):.3f})"
    )


if __name__ == "__main__":
    main()
