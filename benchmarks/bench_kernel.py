"""Benchmark and cross-check of the compiled kernel (hsi_crowd.kernel._kernel vs a candidate).

Usage::

    python benchmarks/bench_kernel.py check   [--ref MOD] [--new MOD]   # correctness gates
    python benchmarks/bench_kernel.py speed   [--ref MOD] [--new MOD] [--reps 3] [--quick]
    python benchmarks/bench_kernel.py compile [--new MOD]               # cold compile time

MOD is a module name (default: both ``hsi_crowd.kernel._kernel``, which measures the installed
kernel alone) or a path to a .py file holding a kernel: to compare a candidate or an
old kernel, e.g. ``--ref /tmp/kernel_old.py`` (``git show REV:hsi_crowd/kernel/_kernel.py``).

``check`` runs the scripted cases (one walker across the paper bridge through the
simulation API; 10 and 100 walkers with staggered arrivals on the bridge and on
rigid ground; RK4 and Newmark; the three control laws) with both kernels and prints
the largest relative differences of peak midspan displacement / acceleration,
event times, final walker states and per-walker accumulators; then checks that a
crowd of one gives exactly the single walker's answer and that reruns are bitwise
identical.

``speed`` measures pedestrian-steps per second of ``run`` alone (after compilation)
for 1, 10, 100, 1000 walkers and 1, 3, 5, 10 modes, old and new back to back in the
same process, best of ``--reps``, and each as a fraction of the host's scalar FMA
limit measured at the start (``host_probe``: 300 flops per pedestrian-step), because
this shared host's speed drifts by up to ~1.6x over minutes.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import importlib.util
import os
import subprocess
import sys
import tempfile
import time

import numpy as np

try:
    import host_probe
except ImportError:  # imported as benchmarks.bench_kernel
    from benchmarks import host_probe

from hsi_crowd.crowd.walkers import Walkers
from hsi_crowd.kernel import engine
from hsi_crowd.kernel.engine import run_walkers
from hsi_crowd.model import gait
from hsi_crowd.model.bridge import paper_bridge
from hsi_crowd.model.pedestrian import PAPER_WALKER
from hsi_crowd.model.solver import SolverSettings
from hsi_crowd.simulate import walk

MODULES = (engine,)  # the one module that calls the kernel


def load(spec: str):
    """A kernel module from a module name or a file path (older kernels whose ``run``
    took its 30 arguments one by one get the grouped signature, see _grouped_run)."""
    if spec.endswith(".py") and os.path.exists(spec):
        name = "kernel_" + os.path.splitext(os.path.basename(spec))[0]
        s = importlib.util.spec_from_file_location(name, spec)
        mod = importlib.util.module_from_spec(s)
        sys.modules[name] = mod
        s.loader.exec_module(mod)
    else:
        mod = importlib.import_module(spec)
    if not hasattr(mod, "rigid_ground"):
        _add_rigid_ground(mod)
    if mod.run.py_func.__code__.co_argcount == 30:
        return _GroupedKernel(mod)
    return mod


def _add_rigid_ground(mod):
    """An older kernel (before 4590d4b), whose rigid-ground tasks were array entries of their
    own (apex_map, find_gaits, refine_gaits, footfalls): the one entry today's engine calls,
    ``rigid_ground``, as a Python adapter of those (the tasks' numbers are the engine's)."""
    mod.RG_APEX_MAP, mod.RG_FIND_GAIT, mod.RG_REFINE_GAIT, mod.RG_FOOTFALL = range(4)

    def rigid_ground(task, z0, m, k, l0, c, theta0, E0, dt, integ, ctrl, n, T_guess, F, out):
        walkers = (m, k, l0, c, theta0, E0)
        if task == mod.RG_APEX_MAP:
            for q in range(m.size):
                mod.apex_map(z0[q], *(a[q] for a in walkers), dt, integ, ctrl, out[q])
        elif task == mod.RG_FIND_GAIT:
            mod.find_gaits(*walkers, dt, integ, ctrl, n, out)
        elif task == mod.RG_REFINE_GAIT:
            mod.refine_gaits(z0, *walkers, dt, integ, ctrl, out)
        else:
            mod.footfalls(z0, *walkers, dt, integ, ctrl, n, T_guess, F, out)

    mod.rigid_ground = rigid_ground


class _GroupedKernel:
    """An older kernel module seen through the current interface: its flat ``run`` called
    with the grouped arguments (the module's own globals stay as they are, so that its
    other functions still compile against its own ``run``)."""

    def __init__(self, mod):
        self._mod = mod
        self.__name__ = mod.__name__
        self.run = _grouped_run(mod.run)
        self.run_flat = mod.run

    def __getattr__(self, name):
        return getattr(self._mod, name)


def _grouped_run(run_flat):
    """The grouped run(opts, deck, kind, span, walkers, Yb, Vb, stats, rec, EV, C) of the
    current kernel over the flat run of kernels before commit 'kernel blocks'."""

    def run(opts, deck, kind, span, walkers, Yb, Vb, stats, rec, EV, C):
        dt, n_steps, integ, ctrl, rec_every, rec_ped, gait_mode, n_repair = opts
        om, xi, mm, tab = deck
        PD, PI, PHI, X = walkers
        phi_st, ST, ring = stats
        rec_t, rec_st, rec_yv, rec_n, rec_p = rec
        return run_flat(
            dt,
            n_steps,
            integ,
            ctrl,
            om,
            xi,
            mm,
            kind,
            tab,
            span,
            PD,
            PI,
            PHI,
            X,
            Yb,
            Vb,
            phi_st,
            ST,
            ring,
            rec_every,
            rec_t,
            rec_st,
            rec_yv,
            rec_n,
            rec_ped,
            rec_p,
            EV,
            C,
            gait_mode,
            n_repair,
        )

    return run


@contextlib.contextmanager
def use(K):
    """Route the package (its one caller of the kernel, hsi_crowd.kernel.engine) to kernel K."""
    saved = [m.K for m in MODULES]
    for m in MODULES:
        m.K = K
    try:
        yield
    finally:
        for m, k in zip(MODULES, saved):
            m.K = k


# ----------------------------------------------------------------------------------
# cases
# ----------------------------------------------------------------------------------


def crowd_walkers(K, n, solver, seed=1, spread=20.0, thetas_deg=None):
    """n walkers with theta0 in 64..68 deg (k from eq. 8), arrivals staggered over
    ``spread`` seconds, each on its periodic gait found by kernel K."""
    rng = np.random.default_rng(seed)
    if thetas_deg is None:
        thetas_deg = np.linspace(64.0, 68.0, 9)
    th_pool = np.deg2rad(np.asarray(thetas_deg, float))
    m = np.full(th_pool.size, 80.0)
    l0 = np.ones(th_pool.size)
    k = 1600.0 / (l0 * (1.0 - np.sin(th_pool)))
    pool = Walkers(
        mass=m,
        leg_length=l0,
        damping_ratio=np.full(th_pool.size, 0.08),
        theta0=th_pool,
        k_leg=k,
        energy=np.full(th_pool.size, 820.0),
    )
    with use(K):
        gs = engine.find_gaits(
            pool.mass,
            pool.k_leg,
            pool.leg_length,
            pool.c_leg,
            pool.theta0,
            pool.energy,
            walk.gait_solver(PAPER_WALKER, solver),
        )
    ok = gs["status"] == engine.GAIT_STABLE
    idx = rng.choice(np.flatnonzero(ok), n)
    arr = np.sort(rng.uniform(0.0, spread, n)) if n > 1 else np.zeros(1)
    g = gs[idx]
    w = pool.take(idx).replace(
        arrival=arr,
        apex_height=g["apex_height"],
        apex_speed=g["apex_speed"],
        step_time=g["step_time"],
        step_length=g["step_length"],
        accepted=np.ones(n, bool),
    )
    return w, gs


def run_case(
    K,
    walkers: Walkers,
    bridge,
    span,
    solver: SolverSettings,
    stations=(21.0,),
    n_steps=None,
    event_capacity=20000,
    record_every=0,
    record_walker=-1,
    diag=False,
):
    """engine.run_walkers with the kernel K. Returns (the Run, seconds spent in K.run)."""
    r = run_walkers(
        walkers,
        bridge,
        span,
        solver,
        stations=stations,
        record_every=record_every,
        record_walker=record_walker,
        event_capacity=event_capacity,
        check_dt=False,
        n_steps=n_steps,
        kernel=K,
        extra_counters=2 if diag else 0,
    )
    return r, r.run_seconds


def arrays_of(r) -> dict:
    """Every array of a Run by name (outcomes, stations, events, records, end state), for
    bitwise comparisons."""
    out = {f"outcomes.{k}": v for k, v in vars(r.outcomes).items()}
    out.update({f"stations.{k}": v for k, v in r.stations.items()})
    out.update({f"events.{k}": v for k, v in vars(r.events).items()})
    out.update({f"records.{k}": v for k, v in vars(r.records).items() if isinstance(v, np.ndarray)})
    out.update({f"records.walker.{k}": v for k, v in (r.records.walker or {}).items()})
    out.update(
        {
            "modal_displacement": r.modal_displacement,
            "modal_velocity": r.modal_velocity,
            "t_end": np.array(r.t_end),
            "counters": np.array(
                [
                    r.counters.steps,
                    r.counters.pedestrian_steps,
                    r.counters.events_located,
                    r.counters.newton_failures,
                    r.counters.root_failures,
                ]
            ),
        }
    )
    return out


def rel(a, b, scale=None):
    """Largest |a - b| / scale (scale: max |b| unless given); NaNs must match."""
    a = np.asarray(a, float)
    b = np.asarray(b, float)
    if a.shape != b.shape:
        return np.inf
    na, nb = np.isnan(a), np.isnan(b)
    if np.any(na != nb):
        return np.inf
    a, b = a[~na], b[~nb]
    if a.size == 0:
        return 0.0
    s = np.max(np.abs(b)) if scale is None else scale
    return float(np.max(np.abs(a - b)) / s) if s > 0 else float(np.max(np.abs(a - b)))


OUTCOME_FIELDS = (
    "n_touchdowns",
    "n_touchdowns_on_deck",
    "first_touchdown",
    "last_touchdown",
    "control_work",
    "max_control_force",
    "mean_control_force",
    "time_on_deck",
    "max_grf",
    "end_time",
    "end_x",
    "control_work_on_deck",
)


def compare(r0, r1):
    """Differences between two Runs (relative to each quantity's scale)."""
    d = {}
    for key, stat in (
        ("peak_w", "peak_displacement"),
        ("peak_a", "peak_acceleration"),
        ("rms_a", "rms_acceleration"),
        ("max_rms1s", "max_1s_rms_acceleration"),
    ):
        d[key] = rel(r1.stations[stat], r0.stations[stat])
    e0, e1 = r0.events, r1.events
    same_ev = len(e0) == len(e1) and all(
        np.array_equal(getattr(e0, k), getattr(e1, k)) for k in ("walker", "kind", "leg")
    )
    d["events_same_sequence"] = bool(same_ev)
    d["n_events"] = (len(e0), len(e1))
    if same_ev and len(e0):
        d["event_t_abs_s"] = float(np.max(np.abs(e1.time - e0.time)))
        d["event_t"] = rel(e1.time, e0.time)
        d["event_x"] = rel(e1.x, e0.x)
    d["phase_reason_same"] = bool(
        np.array_equal(r0.outcomes.crossed, r1.outcomes.crossed)
        and np.array_equal(r0.outcomes.stumble_reason, r1.outcomes.stumble_reason)
    )
    d["X"] = rel(r1.outcomes.final_state, r0.outcomes.final_state)
    d["Y"] = rel(
        np.concatenate([r1.modal_displacement, r1.modal_velocity]),
        np.concatenate([r0.modal_displacement, r0.modal_velocity]),
    )
    accs = {name: rel(getattr(r1.outcomes, name), getattr(r0.outcomes, name)) for name in OUTCOME_FIELDS}
    d["acc"] = max(accs.values())
    d["worst_acc_row"] = max(accs, key=accs.get)
    d["steps_same"] = r0.counters.steps == r1.counters.steps
    d["events_located"] = (r0.counters.events_located, r1.counters.events_located)
    d["newton_fail"] = (r0.counters.newton_failures, r1.counters.newton_failures)
    if r1.counters.polish_substeps >= 0:
        d["max_event_residual_m"] = r1.counters.max_event_residual
        d["polish_substeps"] = r1.counters.polish_substeps
    return d


def worst(d):
    keys = ("peak_w", "peak_a", "rms_a", "max_rms1s", "event_t", "event_x", "X", "Y", "acc")
    return max(d.get(k, 0.0) for k in keys)


def check(Kref, Knew, tol=1e-7):
    print(f"reference kernel: {Kref.__name__}   candidate: {Knew.__name__}")
    ok = True
    # (a1) one walker across the paper bridge through the simulation API
    for integ in ("rk4", "newmark"):
        for ctrl in ("paper", "continuous", "none"):
            solver = SolverSettings(integrator=integ, control=ctrl)
            out = []
            for K in (Kref, Knew):
                with use(K):
                    out.append(walk.simulate_walk(PAPER_WALKER, bridge=paper_bridge(3), solver=solver))
            (a, s0), (b, s1) = out
            num = [k for k in s0 if isinstance(s0[k], float)]
            dsum = max(abs(s1[k] - s0[k]) / max(abs(s0[k]), 1e-300) for k in num if np.isfinite(s0[k]))
            same_status = s0["status"] == s1["status"] and s0["steps"] == s1["steps"]
            n = min(a.sizes["time"], b.sizes["time"])
            dts = max(
                rel(b[v].values[:n], a[v].values[:n])
                for v in ("midspan_displacement", "midspan_acceleration", "com_x", "com_z", "energy", "grf_total")
            )
            same_ev = a.sizes["event"] == b.sizes["event"]
            dev = rel(b["event_time"].values, a["event_time"].values) if same_ev else np.inf
            flag = "OK " if (dsum < tol and dts < tol and dev < tol and same_status) else "BAD"
            ok &= flag == "OK "
            print(
                f"{flag} simulate_walk paper bridge {integ:8s} {ctrl:10s}: status {s1['status']:8s} "
                f"steps {s1['steps']:3d}  summary {dsum:.1e}  time series {dts:.1e}  event times {dev:.1e}  "
                f"peak w {s1['peak_midspan_displacement_m']:.6e} m  peak a {s1['peak_midspan_acceleration_m_s2']:.6e}"
            )
    # (a2) crowds with staggered arrivals, bridge and rigid ground
    for n in (10, 100):
        for integ in ("rk4", "newmark"):
            for ctrl in ("paper", "continuous", "none"):
                for deck in ("bridge", "rigid"):
                    if n == 100 and integ == "newmark" and deck == "rigid":
                        continue
                    solver = SolverSettings(integrator=integ, control=ctrl)
                    bridge = paper_bridge(3) if deck == "bridge" else None
                    res = []
                    for K in (Kref, Knew):
                        w, _ = crowd_walkers(K, n, solver, spread=2.0 * n**0.5 if n > 1 else 0.0)
                        r, sec = run_case(K, w, bridge, 42.0, solver, stations=(21.0, 10.5), diag=K is Knew)
                        res.append(r)
                    d = compare(res[0], res[1])
                    good = worst(d) < tol and d["events_same_sequence"] and d["phase_reason_same"] and d["steps_same"]
                    ok &= good
                    print(
                        f"{'OK ' if good else 'BAD'} crowd n={n:3d} {deck:6s} {integ:8s} {ctrl:10s}: "
                        f"worst {worst(d):.1e} (peak w {d['peak_w']:.1e}, peak a {d['peak_a']:.1e}, "
                        f"event t {d.get('event_t', 0):.1e} [{d.get('event_t_abs_s', 0):.1e} s], "
                        f"X {d['X']:.1e}, acc {d['acc']:.1e} {d['worst_acc_row']}) "
                        f"events {d['n_events']} located {d['events_located']} "
                        f"res {d.get('max_event_residual_m', float('nan')):.1e} m polish {d.get('polish_substeps', -1)}"
                    )
    # (b) a crowd of one = the single walker (same call path, engine.run_walkers)
    solver = SolverSettings()
    with use(Knew):
        g = gait.find_gait(PAPER_WALKER, solver)
        ds1, s1 = walk.simulate_walk(PAPER_WALKER, bridge=paper_bridge(3), solver=solver, gait=g)
        wa = walk.start_on_gait(PAPER_WALKER, g, solver.approach_steps)
        r = engine.run_walkers(
            wa, paper_bridge(3), 42.0, solver, stations=(21.0,), record_every=0, record_walker=-1, event_capacity=0
        )
    same = (
        r.stations["peak_displacement"][0] == s1["peak_midspan_displacement_m"]
        and r.stations["peak_acceleration"][0] == s1["peak_midspan_acceleration_m_s2"]
        and r.outcomes.control_work[0] == ds1.attrs["control_work_j"]
        and r.outcomes.max_control_force[0] == s1["max_control_force_n"]
    )
    ok &= same
    print(f"{'OK ' if same else 'BAD'} crowd of one (no recording, no event log) == simulate_walk bitwise: {same}")
    # (c) determinism
    for integ in ("rk4", "newmark"):
        solver = SolverSettings(integrator=integ)
        w, _ = crowd_walkers(Knew, 100, solver, spread=20.0)
        r1, _ = run_case(Knew, w, paper_bridge(3), 42.0, solver)
        r2, _ = run_case(Knew, w, paper_bridge(3), 42.0, solver)
        a1, a2 = arrays_of(r1), arrays_of(r2)
        same = all(np.array_equal(a1[k], a2[k], equal_nan=True) for k in a1)
        ok &= same
        print(f"{'OK ' if same else 'BAD'} rerun bitwise identical ({integ}, 100 walkers): {same}")
    print("ALL OK" if ok else "SOME CHECKS FAILED")
    return ok


# ----------------------------------------------------------------------------------
# throughput
# ----------------------------------------------------------------------------------


def speed_case(K, n, nm, seconds, integ="rk4", ctrl="paper", reps=3, pool=None):
    """Pedestrian-steps per second of K.run: n walkers all on the deck (started on
    their gaits at x in [2, 30] m, arrivals staggered over 0.6 s), ``seconds``
    simulated, best of reps."""
    solver = SolverSettings(integrator=integ, control=ctrl)
    w, gs = pool
    rng = np.random.default_rng(7)
    idx = rng.integers(0, w.n, n)
    walkers = w.take(idx).replace(
        arrival=np.sort(rng.uniform(0.0, 0.6, n)) if n > 1 else np.zeros(1),
        x0=rng.uniform(2.0, 30.0, n) if n > 1 else np.full(1, -2.0),
    )
    bridge = paper_bridge(nm)
    n_steps = int(round(seconds / solver.dt))
    best = np.inf
    r = None
    for _ in range(reps):
        r, sec = run_case(K, walkers, bridge, 42.0, solver, stations=(21.0, 10.5), n_steps=n_steps, event_capacity=0)
        best = min(best, sec)
    return r.counters.pedestrian_steps / best, r.counters.events_located / max(r.counters.steps, 1)


def speed(Kref, Knew, reps=3, quick=False, ns=(1, 10, 100, 1000), modes=(1, 3, 5, 10)):
    print(f"nproc {os.cpu_count()}  load average {os.getloadavg()}")
    probe0 = host_probe.scalar_flops()
    print(host_probe.describe(probe0))
    solver = SolverSettings()
    pools = {K: crowd_walkers(K, 50, solver) for K in (Kref, Knew)}
    # warm-up (compilation or cache load) outside the timings
    for K in (Kref, Knew):
        speed_case(K, 2, 3, 0.01, reps=1, pool=pools[K])
    print(f"{'case':34s} {'ref Mps/s':>10s} {'new Mps/s':>10s} {'ratio':>7s} {'events/step':>12s} {'new/limit':>9s}")
    for integ, ctrl in (("rk4", "paper"), ("rk4", "continuous"), ("newmark", "paper")):
        for n in ns:
            for nm in modes:
                if (integ != "rk4" or ctrl != "paper") and nm != 3:
                    continue
                # simulated time: about 2e5 pedestrian-steps for the reference, at least 0.5 s
                sec_ref = max(0.5, min(20.0, 2e5 / n * 1e-3)) if not quick else max(0.2, min(5.0, 5e4 / n * 1e-3))
                sec_new = sec_ref * (5 if not quick else 2)
                vr, evr = speed_case(Kref, n, nm, sec_ref, integ, ctrl, reps, pools[Kref])
                vn, evn = speed_case(Knew, n, nm, sec_new, integ, ctrl, reps, pools[Knew])
                print(
                    f"{integ:7s} {ctrl:10s} n={n:4d} modes={nm:2d}  {vr / 1e6:10.3f} {vn / 1e6:10.3f} "
                    f"{vn / vr:7.1f} {evn:12.3f} {host_probe.fraction(vn, probe0):9.1%}",
                    flush=True,
                )
    print(f"load average {os.getloadavg()}")
    print(host_probe.describe(host_probe.scalar_flops()) + " (at the end; new/limit used the start's)")


def compile_time(spec):
    """Cold compile time of the kernel (empty Numba cache) in a fresh process."""
    code = f"""
import time, numpy as np, sys
sys.path.insert(0, {os.path.dirname(os.path.dirname(os.path.abspath(__file__)))!r})
t0 = time.perf_counter()
from benchmarks.bench_kernel import load, use, run_case, crowd_walkers
K = load({spec!r})
from hsi_crowd.model.solver import SolverSettings
from hsi_crowd.model.bridge import paper_bridge
t1 = time.perf_counter()
for integ in ("rk4", "newmark"):
    s = SolverSettings(integrator=integ)
    w, _ = crowd_walkers(K, 2, s)
    run_case(K, w, paper_bridge(3), 42.0, s, n_steps=10)
t2 = time.perf_counter()
print(f"import {{t1 - t0:.1f}} s, first calls (find_gaits + run, compile or cache load) {{t2 - t1:.1f}} s")
"""
    for label in ("cold (empty cache)", "warm (from the on-disk cache)"):
        if label.startswith("cold"):
            cache = tempfile.mkdtemp(prefix="numba_cache_")
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        t0 = time.perf_counter()
        out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=False)
        print(
            f"{spec} {label}: {out.stdout.strip()} {out.stderr.strip()[-500:]} "
            f"(process {time.perf_counter() - t0:.1f} s)"
        )


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("what", choices=("check", "speed", "compile"))
    p.add_argument("--ref", default="hsi_crowd.kernel._kernel")
    p.add_argument("--new", default="hsi_crowd.kernel._kernel")
    p.add_argument("--reps", type=int, default=3)
    p.add_argument("--quick", action="store_true")
    p.add_argument("--n", type=int, nargs="*", default=[1, 10, 100, 1000])
    p.add_argument("--modes", type=int, nargs="*", default=[1, 3, 5, 10])
    a = p.parse_args(argv)
    if a.what == "compile":
        compile_time(a.new)
        return 0
    Kref, Knew = load(a.ref), load(a.new)
    if a.what == "check":
        return 0 if check(Kref, Knew) else 1
    speed(Kref, Knew, a.reps, a.quick, tuple(a.n), tuple(a.modes))
    return 0


if __name__ == "__main__":
    sys.exit(main())
