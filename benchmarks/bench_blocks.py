"""Where the kernel's time goes: cycles per pedestrian-step of each block of the time loop.

    python benchmarks/bench_blocks.py [--ns 1 10 40 100] [--setra 3] [--kernel FILE]

Writes an instrumented copy of the kernel (``hsi_crowd/kernel/_kernel.py``, or ``--kernel``)
into a temporary folder: the time-stamp counter (``llvm.readcyclecounter``, ``rdtsc`` on
x86) is read before and after every call of the named blocks below, in ``run``, ``_steps``,
``_screen_events`` and ``_repair``, and the differences are summed into extra entries of the
counter array. The copy is compiled with its own Numba cache (the first run takes minutes), then
runs crowds of ``--ns`` walkers on the deck (3 modes, dt = 1 ms, RK4, the paper's control,
2 s; as ``bench_kernel.py speed``) and ``--setra`` Sétra III realizations (the interaction
run only: the paired force models and the gait lookup are not in the kernel's run).

The counter ticks at the processor's nominal rate, not its current clock: the figures are
reference cycles (printed with the counter's rate measured against ``time.perf_counter``).
Each read costs some 20-40 cycles and stops reordering across it, so a block of a few
cycles reads high; the totals are for comparing blocks and versions measured alike, not
absolute costs. Blocks nested in others (``_repair`` in the screen, ``_walker_steps`` and
the one-walker steps in ``_steps``, the calls inside ``_repair``) are printed indented under
them; the repair's blocks also in cycles per located event.
"""

from __future__ import annotations

import argparse
import hashlib
import importlib.util
import os
import re
import sys
import tempfile
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import bench_kernel as B  # noqa: E402
import host_probe  # noqa: E402

KERNEL = os.path.join(os.path.dirname(HERE), "hsi_crowd", "kernel", "_kernel.py")

# (block, call name, parent block or None[, the one function whose call sites it times]);
# every call site of the name in TIMED_IN is timed (the calls inside _repair as blocks of
# their own, under "repairs")
BLOCKS = (
    ("steps", "_steps", None),
    ("one walker's own steps", "_walker_steps", "steps"),
    ("grid point", "_grid_point", "steps"),
    ("interval start", "_interval_start", "steps"),
    ("stage state", "_stage_state", "steps"),
    ("stage evaluation", "_evaluate", "steps"),
    ("first stage", "_first_stage", "steps"),
    ("RK4 update (row views)", "_rk4_walkers", "steps"),
    ("event screen", "_screen_events", "steps"),
    ("repairs", "_repair", "event screen"),
    ("take interval", "_take_interval", "steps"),
    ("substep residual", "_g_state", "steps"),
    ("contact switch", "_switch", "steps"),
    ("end-of-step checks", "_end_of_step", "steps"),
    ("partition (slot ranges)", "_slot_ranges", "steps"),
    ("slot split kept", "_keep_split", "steps"),
    ("the walker's loads as the step took them", "_rk4_loads", "repairs", "_repair"),
    ("their deck response", "_rk4_modal_load", "repairs", "_repair"),
    ("the rest of the deck's interpolant", "_deck_coeffs", "repairs", "_repair"),
    ("substeps (to the event, polish, rest)", "_rk4_az", "repairs", "_repair"),
    ("residuals at the substeps' ends", "_g_state", "repairs", "_repair"),
    ("single evaluations (_eval1)", "_eval1", "repairs", "_repair"),
    ("deck accelerations under the walker", "_accel_here", "repairs", "_repair"),
    ("the switch", "_switch", "repairs", "_repair"),
    ("the screen of the rest of the step", "_screen_walker", "repairs", "_repair"),
)
TIMED_IN = ("run", "_steps", "_screen_events", "_repair")

INTRINSIC = '''

@intrinsic
def _tsc(typingctx):
    """The time-stamp counter (bench_blocks.py's instrumentation)."""
    from llvmlite import ir as _ir

    def codegen(context, builder, signature, args):
        fn = cgutils.get_or_insert_function(builder.module, _ir.FunctionType(_ir.IntType(64), []),
                                            "llvm.readcyclecounter")
        return builder.call(fn, [])

    return types.int64(), codegen


@njit(cache=True)
def tsc_now():
    return _tsc()

'''


def _call_end(lines, i, col):
    """Index of the line where the call opened at lines[i][col] closes."""
    depth = 0
    for j in range(i, len(lines)):
        start = col if j == i else 0
        for ch in lines[j][start:]:
            if ch == "(":
                depth += 1
            elif ch == ")":
                depth -= 1
                if depth == 0:
                    return j
    raise ValueError(f"unclosed call at line {i + 1}")


def instrument(src: str) -> tuple[str, int]:
    """The kernel's source with its blocks timed into C[NC + 2 + k]; the number of sites."""
    lines = src.splitlines()
    out = []
    func = None
    sites = 0
    index = {(b[3] if len(b) > 3 else None, b[1]): k for k, b in enumerate(BLOCKS)}
    names = sorted({b[1] for b in BLOCKS})
    pat = re.compile(r"^(\s*)(?:[\w\[\], ]+=\s*)?(" + "|".join(re.escape(n) for n in names) + r")\(")
    i = 0
    while i < len(lines):
        line = lines[i]
        m = re.match(r"^def (\w+)\(", line)
        if m:
            func = m.group(1)
        m = pat.match(line)
        if m and func in TIMED_IN and not line.lstrip().startswith("def "):
            ind, name = m.group(1), m.group(2)
            k = index.get((func, name), index.get((None, name)))
            if k is None:
                out.append(line)
                i += 1
                continue
            j = _call_end(lines, i, line.index(name + "(") + len(name))
            out.append(f"{ind}_tb{k} = _tsc()")
            out.extend(lines[i : j + 1])
            # (guarded: the gait search and the footfalls call run with a counter array of NC)
            out.append(f"{ind}if C.shape[0] > NC + 2 + {k}:")
            out.append(f"{ind}    C[NC + 2 + {k}] += _tsc() - _tb{k}")
            sites += 1
            i = j + 1
            continue
        out.append(line)
        i += 1
    text = "\n".join(out) + "\n"
    # the intrinsic after the imports (before the first jitted function)
    at = text.index("\n@njit")
    return text[:at] + INTRINSIC + text[at:], sites


class Profiled:
    """The instrumented kernel module with ``run`` given a counter array long enough for
    the blocks (the engine allocates the kernel's own NC + 2); sums the blocks' cycles and
    the pedestrian-steps over calls."""

    def __init__(self, mod):
        self._mod = mod
        self.__name__ = mod.__name__
        self.reset()

    def reset(self):
        self.sums = np.zeros(len(BLOCKS), np.int64)
        self.ped_steps = 0
        self.events = 0

    def run(self, *args):
        C = args[-1]
        big = np.zeros(self._mod.NC + 2 + len(BLOCKS), np.int64)
        big[: C.size] = C
        out = self._mod.run(*args[:-1], big)
        C[:] = big[: C.size]
        self.sums += big[self._mod.NC + 2 :]
        self.ped_steps += int(big[self._mod.C_PEDSTEPS])
        self.events += int(big[self._mod.C_EVENTS_LOCATED])
        return out

    def __getattr__(self, name):
        return getattr(self._mod, name)


def load_profiled(path):
    src, sites = instrument(open(path).read())
    # a folder named by the instrumented source: a second run loads the copy's Numba cache
    folder = os.path.join(tempfile.gettempdir(), "hsi_blocks_" + hashlib.sha1(src.encode()).hexdigest()[:12])
    os.makedirs(folder, exist_ok=True)
    dst = os.path.join(folder, "_kernel_blocks.py")
    with open(dst, "w") as f:
        f.write(src)
    spec = importlib.util.spec_from_file_location("_kernel_blocks", dst)
    mod = importlib.util.module_from_spec(spec)
    sys.modules["_kernel_blocks"] = mod
    spec.loader.exec_module(mod)
    print(f"instrumented {sites} call sites of {len(BLOCKS)} blocks ({dst})")
    return Profiled(mod)


def tsc_rate(P):
    P.tsc_now()
    t0, c0 = time.perf_counter(), P.tsc_now()
    time.sleep(0.3)
    t1, c1 = time.perf_counter(), P.tsc_now()
    return (c1 - c0) / (t1 - t0)


def report(label, P, rate):
    """Cycles per pedestrian-step of each block since P.reset()."""
    ped = max(P.ped_steps, 1)
    per = P.sums / ped
    print(
        f"\n{label}: {P.ped_steps:.4g} pedestrian-steps, {ped / (P.sums[0] / rate) / 1e6:.2f}e6 per s "
        "in _steps (instrumented); reference cycles per pedestrian-step:"
    )
    ev = max(P.events, 1)
    print(
        f"  ({P.events} events located, {P.events / ped:.4f} per pedestrian-step; the repairs' blocks "
        "also in cycles per event)"
    )

    def tree(parent, depth):
        # each block, then its children (depth-first, in the order of BLOCKS)
        for k, (name, _, up, *_) in enumerate(BLOCKS):
            if up != parent:
                continue
            if P.sums[k]:
                per_event = f"   {P.sums[k] / ev:9.0f} per event" if depth >= 2 else ""
                print(f"  {'  ' * depth}{name:40s} {per[k]:8.1f}{per_event}")
            tree(name, depth + 1)

    tree(None, 0)
    top = [k for k, (_, _, parent, *_) in enumerate(BLOCKS) if parent == "steps"]
    print(f"    {'(the loop between the blocks)':40s} {per[0] - sum(per[k] for k in top):8.1f}")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ns", type=int, nargs="*", default=[1, 10, 40, 100])
    ap.add_argument("--setra", type=int, default=3, help="Sétra III realizations (0: none)")
    ap.add_argument("--kernel", default=KERNEL, help="kernel source to instrument")
    a = ap.parse_args(argv)
    from hsi_crowd.model.solver import SolverSettings

    P = load_profiled(a.kernel)
    rate = tsc_rate(P)
    print(f"time-stamp counter {rate / 1e9:.3f} GHz; " + host_probe.describe(host_probe.scalar_flops()))
    pool = B.crowd_walkers(P, 50, SolverSettings())
    B.speed_case(P, 2, 3, 0.01, reps=1, pool=pool)  # compile
    for n in a.ns:
        P.reset()
        B.speed_case(P, n, 3, 40.0 if n == 1 else 2.0, reps=1, pool=pool)
        report(f"{n} walker(s) on the deck", P, rate)
    if a.setra:
        from hsi_crowd.study.files import load_study
        from hsi_crowd.study.realization import run_realization

        study = load_study(os.path.join(os.path.dirname(HERE), "pipelines", "study_setra_III.toml"))
        with B.use(P):
            run_realization(study, 0)
            P.reset()
            for i in range(1, a.setra + 1):
                run_realization(study, i)
        report(f"Sétra III realizations 1..{a.setra} (their interaction runs)", P, rate)
    return 0


if __name__ == "__main__":
    sys.exit(main())
