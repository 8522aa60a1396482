"""The crowd's loops over rows of a fixed length (hsi_crowd.kernel._kernel: _evaluate_flat, the
one-pass stage evaluation; _grid_walkers_flat and _end_walkers_flat, the bookkeeping at a grid
point and after a step) against the row-view loops they replace.

Crowds of up to 520 walkers take the flat loops (on a 3-mode deck the one-pass evaluation too),
whose rows have a fixed length; larger crowds keep the loops over row views (_evaluate_crowd,
_rk4_walkers, the walkers' loops of _grid_point and _end_of_step).
The same 30 walkers are run twice: alone (the one-pass path) and followed by 491 walkers who
arrive after the run's last step (the rows are then 528 slots long: the row-view path). The
late walkers never enter, so both runs simulate the same physics, and the walkers' records
and the stations' statistics must agree. The two paths compute the same arithmetic; only the
placement of the legs' fused multiply-adds differs (the compiler chooses it from where the
deck's deflection comes from: a register or a row), so the results differ in the last bits,
amplified through the event instants over the crossing. A walker evaluated with another's
row, a stance-leg slot skipped or an RK4 update missed would change them by far more.
"""

from __future__ import annotations

import numpy as np
import pytest

from hsi_crowd.kernel import engine
from hsi_crowd.model.solver import SolverSettings

N_CROWD = 30
N_LATE = 491  # 30 + 491 = 521 walkers: rows of 528 slots, longer than the one-pass path's 520
GLOBAL = 1 << 40  # events located for the whole crowd
REPAIR = 1  # events repaired walker by walker, slots split by support
# [relative] rounding differences (about 1e-16 per operation) grow through the event
# instants over a 30-s crossing; the largest seen was 3.1e-10 (continuous control, events
# located for the whole crowd), stations 6.5e-11
RTOL = 1e-8


@pytest.mark.parametrize("control", ["paper", "continuous"])
@pytest.mark.parametrize("repair_from", [REPAIR, GLOBAL])
def test_one_pass_evaluation_equals_the_row_view_loops(
    paper_walker, paper_bridge3, walker_arrays, control, repair_from
):
    s = SolverSettings(dt=1e-3, control=control)
    x0 = -2.0 - 0.37 * np.arange(N_CROWD)
    crowd = walker_arrays(paper_walker, x0, 0.9831, arrival=np.linspace(0.0, 6.0, N_CROWD))
    late = walker_arrays(paper_walker, np.full(N_LATE, -2.0), 0.9831, arrival=np.full(N_LATE, 1e4))
    both = crowd.take(np.r_[np.arange(N_CROWD), np.zeros(N_LATE, int)]).replace(
        x0=np.r_[crowd.x0, late.x0], arrival=np.r_[crowd.arrival, late.arrival]
    )
    n_steps = 45_000  # 45 s: every walker of the crowd has crossed the 42-m deck
    runs = [
        engine.run_walkers(
            w, paper_bridge3, paper_bridge3.span, s, stations=(21.0, 10.5), n_steps=n_steps, repair_from=repair_from
        )
        for w in (crowd, both)
    ]
    one_pass, row_views = (r.outcomes for r in runs)
    assert np.all(one_pass.n_touchdowns > 40)  # they crossed the deck, through many events
    assert np.all(row_views.n_touchdowns[N_CROWD:] == 0)  # the late walkers never entered
    np.testing.assert_array_equal(row_views.n_touchdowns[:N_CROWD], one_pass.n_touchdowns)
    for name in ("final_state", "control_work", "max_grf", "end_time", "step_frequency"):
        a = np.asarray(getattr(one_pass, name))
        b = np.asarray(getattr(row_views, name))[:N_CROWD]
        np.testing.assert_allclose(b, a, rtol=RTOL, atol=1e-12, err_msg=name)
    for k, v in runs[0].stations.items():
        np.testing.assert_allclose(runs[1].stations[k], v, rtol=RTOL, atol=0.0, err_msg=k)
