"""Evaluations per event location: Newton on the interpolant's slope against the Illinois
regula falsi it replaced (issue 15, part 2).

    python benchmarks/bench_locate.py [--n 2000] [--seed 1]

The kernel locates an event on the quintic Hermite interpolant of a step, where the event
function g(theta) (theta the fraction of the step) has a sign change, to |g| < 1e-13 m
(``_ROOT_TOL``), and returns the slope dg/dtheta there for the substep's Newton polish. Over a
1 ms step g is nearly linear. This script counts the evaluations of g that the two iterations
make on model event functions of a step, cubics with the slopes and curvatures of the
paper's walkers (a swing-leg tip descending at 0.1-0.6 m/s; the curvature of 10 m/s^2 for a
touch-down, 40 m/s^2 for the trailing leg's length at a toe-off), the root uniform over the
step, both ends known to the screen as in the kernel:

* before (to 7a5a312): the Illinois regula falsi from the secant, then g at theta +- 1e-6 for a
  central-difference slope;
* now: Newton's method from the secant on the exact slope (each evaluation gives g and
  dg/dtheta), kept inside the bracket by a bisection where a step leaves it.

The iterations are written here in Python with the kernel's stopping rules; the kernel's own
speed is measured by ``bench_ab.py``.
"""

from __future__ import annotations

import argparse
import random

ROOT_TOL = 1e-13  # [m] the kernel's _ROOT_TOL


def _false_position(ta, tb, ga, gb):
    tc = tb - gb * (tb - ta) / (gb - ga)
    return tc if ta < tc < tb else 0.5 * (ta + tb)


def illinois_then_difference(g, ga, gb):
    """Evaluations of the former location (the regula falsi, then two for the slope)."""
    n, ta, tb, side, it = 0, 0.0, 1.0, 0, 0
    tc = _false_position(ta, tb, ga, gb)
    while True:
        v = g(tc)
        n += 1
        if abs(v) < ROOT_TOL or tb - ta < 1e-15 or it == 100:
            return n + 2, tc
        if v > 0.0:
            ta, ga = tc, v
            if side == -1:
                gb *= 0.5
            side = -1
        else:
            tb, gb = tc, v
            if side == 1:
                ga *= 0.5
            side = 1
        it += 1
        tc = _false_position(ta, tb, ga, gb)


def newton_from_secant(g, dg, ga, gb):
    """Evaluations (value and slope) of the current location."""
    n, ta, tb, it = 0, 0.0, 1.0, 0
    th = _false_position(ta, tb, ga, gb)
    while True:
        v, d = g(th), dg(th)
        n += 1
        if abs(v) < ROOT_TOL or tb - ta < 1e-15 or it == 100:
            return n, th
        if v > 0.0:
            ta, ga = th, v
        else:
            tb, gb = th, v
        it += 1
        tn = th - v / d
        th = tn if ta < tn < tb else 0.5 * (ta + tb)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--n", type=int, default=2000, help="model events per kind")
    p.add_argument("--seed", type=int, default=1)
    args = p.parse_args(argv)
    rng = random.Random(args.seed)
    h = 1e-3  # [s] the step
    for label, curv in (("touch-down", 10.0), ("toe-off", 40.0)):
        n_old = n_new = 0
        worst = 0.0
        for _ in range(args.n):
            r = rng.random()
            c1 = -rng.uniform(0.1, 0.6) * h  # [m per step]
            c2 = rng.uniform(-0.5, 0.5) * curv * h * h
            c3 = rng.uniform(-0.5, 0.5) * curv * h * h * 1e-2
            c0 = -(c1 * r + c2 * r * r + c3 * r**3)

            def g(t, c0=c0, c1=c1, c2=c2, c3=c3):
                return c0 + c1 * t + c2 * t * t + c3 * t**3

            def dg(t, c1=c1, c2=c2, c3=c3):
                return c1 + 2.0 * c2 * t + 3.0 * c3 * t * t

            a, ta = illinois_then_difference(g, g(0.0), g(1.0))
            b, tb = newton_from_secant(g, dg, g(0.0), g(1.0))
            n_old += a
            n_new += b
            worst = max(worst, abs(ta - tb))
        print(
            f"{label}: evaluations per location {n_old / args.n:.2f} before (regula falsi and 2 for the slope), "
            f"{n_new / args.n:.2f} now (each with its slope); roots agree within {worst:.1e} of a step"
        )


if __name__ == "__main__":
    main()
