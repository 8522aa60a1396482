"""Where the compiled kernel's time goes, instruction by instruction (issue 15, part 2).

    python benchmarks/bench_native.py [--case setra|crowd|walk] [--walkers 100] [--seconds 25]
                                      [--loops 20] [--keep DIR]
    python benchmarks/bench_native.py --from DIR [--loops 40] [--show START END]

``bench_blocks.py`` times the blocks of the time loop with the cycle counter; this script
looks inside them. It runs a case under ``perf record -e cpu-clock`` (the host's timer: these
virtual machines expose no hardware counters), then dumps the process's anonymous
executable mappings, which hold the code Numba loaded, and disassembles them with
``objdump``. Every sample's address is then an instruction of that code. It prints the share
of the samples in the compiled code, and the hottest loops (a backward conditional branch and
its target) with their instruction counts, their square roots and divisions (``Y``:
four-wide AVX, ``S``: scalar) and their hottest instructions. ``--keep DIR`` keeps the samples and the
code; ``--from DIR`` analyses them again, and with ``--show START END`` lists the
instructions of an offset range (hex, from the loop list) with their shares.

A timer sample lands on the instruction after a long one (skid): a division's cost shows on
the instruction that follows it. Loops are named by their shape (a 4-wide loop with two
square roots and two divisions is the two-leg stage loop); offsets are from the start of the
mapping and change with every build.

Cases: ``setra`` (realizations of ``pipelines/study_setra_III.toml``, whole), ``crowd``
(``--walkers`` on the deck at once, 3 modes, dt = 1 ms), ``walk`` (one walker crossing).
Needs ``perf`` and ``objdump`` on the PATH (Linux).
"""

from __future__ import annotations

import argparse
import collections
import ctypes
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
STUDY = os.path.join(os.path.dirname(HERE), "pipelines", "study_setra_III.toml")


def _child(case, walkers, seconds, out):
    """Run the case for ``seconds``, then dump the executable anonymous mappings into out."""
    sys.path.insert(0, HERE)
    if case == "setra":
        from hsi_crowd.study.files import load_study
        from hsi_crowd.study.realization import run_realization

        st = load_study(STUDY)
        run_realization(st, 0)
        i = 1
        t0 = time.time()
        while time.time() - t0 < seconds:
            run_realization(st, i)
            i += 1
        what = f"{i - 1} Setra III realizations"
    else:
        import bench_kernel as B

        from hsi_crowd.model.solver import SolverSettings

        K = B.load("hsi_crowd.kernel._kernel")
        pool = B.crowd_walkers(K, 50, SolverSettings())
        n = 1 if case == "walk" else walkers
        sim = 40.0 if n == 1 else 2.0
        B.speed_case(K, n, 3, 0.05, reps=1, pool=pool)
        t0 = time.time()
        rates = []
        while time.time() - t0 < seconds:
            rates.append(B.speed_case(K, n, 3, sim, reps=1, pool=pool)[0])
        what = (
            f"{n} walker(s), {len(rates)} runs, median {sorted(rates)[len(rates) // 2] / 1e6:.2f}e6 pedestrian-steps/s"
        )
    maps = []
    with open("/proc/self/maps") as f:
        for line in f:
            p = line.split()
            if "x" in p[1] and len(p) < 6:  # anonymous and executable: the JIT's code
                a, b = (int(x, 16) for x in p[0].split("-"))
                path = os.path.join(out, f"map_{a:x}.bin")
                with open(path, "wb") as g:
                    g.write(ctypes.string_at(a, b - a))
                maps.append((a, b, path))
    with open(os.path.join(out, "index.json"), "w") as f:
        json.dump({"maps": maps, "what": what}, f)


def _disassemble(a, path):
    """[(address, text)] of a dumped mapping at address a."""
    txt = subprocess.run(
        ["objdump", "-D", "-b", "binary", "-mi386:x86-64", f"--adjust-vma={a:#x}", "--no-show-raw-insn", path],
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    out = []
    for line in txt.splitlines():
        m = re.match(r"\s*([0-9a-f]+):\s+(.*)", line)
        if m:
            out.append((int(m.group(1), 16), m.group(2).strip()))
    return out


def _kinds(body):
    k = collections.Counter()
    for _, t in body:
        op = t.split()[0] if t else ""
        for name in ("sqrt", "div"):
            if op.startswith("v" + name):
                k[name + ("Y" if "ymm" in t else "S")] += 1
        if op.startswith("call"):
            k["call"] += 1
    return ", ".join(f"{v} {n}" for n, v in sorted(k.items())) or "-"


def analyse(out, ips, n_loops, show):
    idx = json.load(open(os.path.join(out, "index.json")))
    total = len(ips)
    print(f"case: {idx['what']}; {total} timer samples")
    best = None
    for a, b, path in idx["maps"]:
        n = sum(1 for ip in ips if a <= ip < b)
        if best is None or n > best[0]:
            best = (n, a, b, path)
    n_jit, a, b, path = best
    print(f"in the hottest anonymous code mapping ({b - a} bytes at {a:#x}): {n_jit / total:.1%} of the samples")
    ins = _disassemble(a, path)
    c = collections.Counter(ip - a for ip in ips if a <= ip < b)
    off = [(x - a, t) for x, t in ins]
    if show:
        lo, hi = (int(s, 16) for s in show)
        for o, t in off:
            if lo <= o < hi:
                print(f"{o:7x} {100 * c.get(o, 0) / n_jit:6.2f}%  {t[:100]}")
        return
    loops = []
    for o, t in off:
        m = re.match(r"(j[a-z]+)\s+0x([0-9a-f]+)", t)
        if m and m.group(1) != "jmp":
            tgt = int(m.group(2), 16) - a
            if 0 < o - tgt < 8000:
                loops.append((tgt, o))
    # a loop header with several back edges: one loop, to its last back edge
    last = {}
    for tgt, end in loops:
        last[tgt] = max(end, last.get(tgt, end))
    rows = []
    for tgt, end in last.items():
        body = [(o, t) for o, t in off if tgt <= o <= end]
        s = sum(c.get(o, 0) for o, _ in body)
        rows.append((s, tgt, end, body))
    rows.sort(key=lambda r: -r[0])
    print("\nthe hottest loops (share of the compiled code's samples; nested loops counted in each):")
    for s, tgt, end, body in rows[:n_loops]:
        hot = sorted(body, key=lambda ot: -c.get(ot[0], 0))[:2]
        hs = "; ".join(f"{o:x} {100 * c.get(o, 0) / n_jit:.1f}% {t.split()[0]}" for o, t in hot)
        print(
            f"  {100 * s / n_jit:5.1f}%  {tgt:6x}-{end:6x}  {len(body):4d} instructions ({_kinds(body)}); hottest: {hs}"
        )


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--case", choices=("setra", "crowd", "walk"), default="setra")
    ap.add_argument("--walkers", type=int, default=100)
    ap.add_argument("--seconds", type=float, default=25.0)
    ap.add_argument("--loops", type=int, default=20)
    ap.add_argument("--keep", help="keep the samples and the dumped code in this folder")
    ap.add_argument("--from", dest="src", help="analyse a folder kept by --keep")
    ap.add_argument("--show", nargs=2, metavar=("START", "END"), help="list an offset range (hex)")
    ap.add_argument("--child", help=argparse.SUPPRESS)
    a = ap.parse_args(argv)
    if a.child:
        _child(a.case, a.walkers, a.seconds, a.child)
        return 0
    for tool in ("perf", "objdump"):
        if shutil.which(tool) is None:
            print(f"bench_native.py needs {tool} on the PATH", file=sys.stderr)
            return 2
    if a.src:
        with open(os.path.join(a.src, "ips.txt")) as f:
            analyse(a.src, [int(x, 16) for x in f.read().split()], a.loops, a.show)
        return 0
    with tempfile.TemporaryDirectory(prefix="hsi_native_") as tmp:
        out = a.keep or tmp
        os.makedirs(out, exist_ok=True)
        data = os.path.join(out, "perf.data")
        cmd = [
            "perf",
            "record",
            "-q",
            "-e",
            "cpu-clock",
            "-c",
            "50000",
            "-o",
            data,
            "--",
            sys.executable,
            os.path.abspath(__file__),
            "--case",
            a.case,
            "--walkers",
            str(a.walkers),
            "--seconds",
            str(a.seconds),
            "--child",
            out,
        ]
        subprocess.run(cmd, check=True)
        txt = subprocess.run(
            ["perf", "script", "-i", data, "-F", "ip"], capture_output=True, text=True, check=True
        ).stdout
        with open(os.path.join(out, "ips.txt"), "w") as f:
            f.write(txt)
        analyse(out, [int(x, 16) for x in txt.split()], a.loops, a.show)
    return 0


if __name__ == "__main__":
    sys.exit(main())
