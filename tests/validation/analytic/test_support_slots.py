"""A crowd's slots ordered by support (hsi_crowd.kernel._kernel: _partition, _keep_split).

In repair mode the kernel keeps the walkers in double support in the first slots and runs
the others through the stance leg alone; touch-downs above the split are swapped below it
after the step, or, with no room left there, the step returns to ``run`` to partition again.
That bookkeeping is right only if it moves whole walkers (every row of a slot, its feet's
mode shapes and the slot maps together) and if the stance-leg evaluation is the two-leg one
in single support. Identical walkers in lock-step on the bridge must end bitwise alike
although the first single-support phase runs 8 of them through the two-leg loop and 12
through the stance-leg loop; then all twenty touch down in one step with fewer free slots
below the split than touch-downs above it, so the no-room path runs. On rigid ground, from
different places (lock-step, and with arrivals spread so that touch-downs are swapped below
the split one by one), each must walk as the same walker alone.
(tests/validation/analytic/test_event_repair.py covers mixed crowds of 6 and 12 walkers,
which run split as well.)
"""

from __future__ import annotations

import numpy as np
import pytest

from hsi_crowd.kernel import engine
from hsi_crowd.model.solver import SolverSettings

GLOBAL = 1 << 40
REPAIR = 1


def _lockstep(walker_arrays, walker, n):
    """n copies of one walker, all starting at the same place and instant."""
    return walker_arrays(walker, np.full(n, -2.0), 0.9831, arrival=np.zeros(n))


def test_identical_walkers_through_the_split_end_bitwise_alike(paper_walker, paper_bridge3, walker_arrays):
    """On the bridge, in lock-step. At the start all are in single support: the split (the
    4 spare slots rounded to 8) runs copies 0-7 through the two-leg loop and 8-19 through
    the stance-leg loop, so a last-digit difference between the two evaluations would part
    them; their common touch-down then takes the no-room path (back to run(), partitioned
    again), which must leave every copy's rows whole. (Swaps between identical copies
    would be invisible here: the rigid-ground test below spreads them.)"""
    s = SolverSettings(dt=1e-3)
    wa = _lockstep(walker_arrays, paper_walker, 20)
    r = engine.run_walkers(wa, paper_bridge3, paper_bridge3.span, s, stations=(21.0,), repair_from=REPAIR)
    oc = r.outcomes
    assert np.all(oc.n_touchdowns > 20)  # they crossed the deck, through many events
    # every walker saw the same deck and took the same repairs, whichever loop evaluated it
    for j in range(1, wa.n):
        np.testing.assert_array_equal(oc.final_state[j], oc.final_state[0])
        assert oc.control_work[j] == oc.control_work[0]
        assert oc.max_grf[j] == oc.max_grf[0]
        assert oc.end_time[j] == oc.end_time[0]
        np.testing.assert_array_equal(oc.last_touchdown[j], oc.last_touchdown[0])


@pytest.mark.parametrize("spread", [0.0, 0.4])
def test_split_crowd_on_rigid_ground_is_each_walker_alone(paper_walker, walker_arrays, spread):
    """Without a deck the repair is exact, so each walker of the crowd, split, swapped and
    re-partitioned, must walk as the same walker alone (global scheme, no split): a walker
    evaluated with the wrong legs, or two walkers' rows or slot maps mixed by a swap, would
    change its record, not a last digit. In lock-step (spread 0) all touch down in one step
    and the no-room path runs; with arrivals spread over 0.4 s the touch-downs above the
    split come one by one and are swapped below it."""
    s = SolverSettings(dt=1e-3)
    # each from its own place, so that every walker's record is its own
    x0 = -2.0 - 0.1 * np.arange(20)
    wa = walker_arrays(paper_walker, x0, 0.9831, arrival=np.linspace(0.0, spread, 20))
    crowd = engine.run_walkers(wa, None, 25.0, s, repair_from=REPAIR).outcomes
    for j in range(wa.n):
        alone = engine.run_walkers(wa.take([j]), None, 25.0, s, repair_from=GLOBAL).outcomes
        assert alone.n_touchdowns[0] > 20
        # the same RK4 substeps; only the rounding of separately compiled code paths
        # differs (fused multiply-adds): 1e-11 relative, as in test_event_repair
        np.testing.assert_allclose(crowd.final_state[j], alone.final_state[0], rtol=1e-11, atol=1e-12)
        assert crowd.n_touchdowns[j] == alone.n_touchdowns[0]
        np.testing.assert_allclose(crowd.control_work[j], alone.control_work[0], rtol=1e-11)
        np.testing.assert_allclose(crowd.end_time[j], alone.end_time[0], rtol=1e-11)
