"""A/B speed of two kernels, interleaved in one process (issue 15's speed gates).

    python benchmarks/bench_ab.py --ref /tmp/kernel_main.py [--new hsi_crowd.kernel._kernel] [--pairs 6]

(``git show main:hsi_crowd/kernel/_kernel.py > /tmp/kernel_main.py`` gives today's main.)

Three cases, each measured in ``--pairs`` pairs in ABBA order (ref, new, new, ref, ...),
so that the host's drift (up to 2x over minutes) falls on both sides alike:

* one walker crossing the paper's bridge (3 modes, dt = 1 ms): pedestrian-steps per
  second of the kernel's ``run`` alone, best of 5 crossings per sample;
* 100 walkers on the deck at once (3 modes, dt = 1 ms, 2 s): pedestrian-steps per second;
* one realization of ``pipelines/study_setra_III.toml`` (the whole realization: crowd draw,
  gaits, the interaction run, the paired force models, statistics): seconds.

Prints every pair, the median ratio new/ref (speed-up, > 1 is faster) with its quartiles,
the median absolute figures, and the host probe at the start and at the end.

Both kernels are first compiled into the Numba cache by a child process, so that the
measuring process loads both from the cache: a kernel compiled in the measuring process ran
one walker 8 % slower than the same kernel loaded from the cache (4.87 against 5.29·10⁶
pedestrian-steps/s, whichever side was compiled there; both loaded: 5.289 and 5.289;
December 22 2026), and a Sétra III realization about 2 % faster.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import bench_kernel as B  # noqa: E402
import host_probe  # noqa: E402

from hsi_crowd.model.solver import SolverSettings  # noqa: E402

STUDY = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "pipelines", "study_setra_III.toml")


def one_walker(K, pool):
    best = 0.0
    for _ in range(5):
        v, _ = B.speed_case(K, 1, 3, 40.0, reps=1, pool=pool)
        best = max(best, v)
    return best


def hundred_walkers(K, pool):
    v, _ = B.speed_case(K, 100, 3, 2.0, reps=1, pool=pool)
    return v


def setra_realization(K, study, index):
    from hsi_crowd.study.realization import run_realization

    with B.use(K):
        t0 = time.perf_counter()
        run_realization(study, index)
        return time.perf_counter() - t0


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--ref", required=True, help="module name or .py file of the reference kernel")
    p.add_argument("--new", default="hsi_crowd.kernel._kernel")
    p.add_argument("--pairs", type=int, default=6)
    p.add_argument("--cases", nargs="*", default=["1", "100", "setra"])
    p.add_argument("--warm-only", action="store_true", help=argparse.SUPPRESS)  # the child below
    a = p.parse_args(argv)
    if not a.warm_only:
        # compile (or load) both kernels in a child process: this one then loads both from the
        # cache, so that neither side runs code compiled in the measuring process
        here = os.path.abspath(__file__)
        warm = ["--ref", a.ref, "--new", a.new, "--pairs", "1", "--cases", *a.cases, "--warm-only"]
        subprocess.run([sys.executable, here, *warm], check=True)
    Kr, Kn = B.load(a.ref), B.load(a.new)
    from hsi_crowd.study.files import load_study

    study = load_study(STUDY)
    if not a.warm_only:
        print(f"nproc {os.cpu_count()}  load average {os.getloadavg()}")
        print(host_probe.describe(host_probe.scalar_flops()))
    solver = SolverSettings()
    pools = {id(K): B.crowd_walkers(K, 50, solver) for K in (Kr, Kn)}
    cases = {
        "1": ("one walker, Mped-steps/s", lambda K, i: one_walker(K, pools[id(K)]) / 1e6, True),
        "100": ("100 walkers, Mped-steps/s", lambda K, i: hundred_walkers(K, pools[id(K)]) / 1e6, True),
        "setra": ("Setra III realization, s", lambda K, i: setra_realization(K, study, 1 + i), False),
    }
    for key in a.cases:
        label, f, higher_better = cases[key]
        # warm both kernels on every input a pair will use (compilation or cache load of each
        # signature, the gait tables), so that no pair times a one-off on one side
        for i in range(a.pairs if key == "setra" else 1):
            f(Kr, i), f(Kn, i)
        if a.warm_only:
            continue
        rows = []
        for i in range(a.pairs):
            order = (Kr, Kn) if i % 2 == 0 else (Kn, Kr)
            got = {id(K): f(K, i) for K in order}
            r, n = got[id(Kr)], got[id(Kn)]
            ratio = n / r if higher_better else r / n
            rows.append((r, n, ratio))
            print(f"  {label} pair {i}: ref {r:.4g}, new {n:.4g}, speed-up {ratio:.3f}", flush=True)
        q = np.quantile([x[2] for x in rows], [0.25, 0.5, 0.75])
        print(
            f"{label}: median ref {statistics.median(x[0] for x in rows):.4g}, new "
            f"{statistics.median(x[1] for x in rows):.4g}; speed-up new/ref {q[1]:.3f} "
            f"(quartiles {q[0]:.3f}-{q[2]:.3f}, {a.pairs} pairs)",
            flush=True,
        )
    if not a.warm_only:
        print(f"load average {os.getloadavg()}")
        print(host_probe.describe(host_probe.scalar_flops()) + " (at the end)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
