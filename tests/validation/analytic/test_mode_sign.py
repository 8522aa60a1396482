"""A mode shape's sign is a convention: negating one mode's shape negates its modal
coordinate and load and leaves every physical quantity as it was.

In floating point the negation is exact (rounding is symmetric, a product of two negated
factors is the same number), so a crowd on a tabulated deck whose first mode is negated
must walk bitwise as on the original, provided no code in the kernel treats a modal
coordinate by its sign. The event screen does bound the deck's highest point from the
modal coordinates (hsi_crowd.kernel._kernel._deck_top: each mode's largest contribution
from the largest and smallest values of its shape); a bound that assumed the first mode's
shape non-negative, as a sine's, would be too low on the negated deck as soon as the deck
rises above its rest level, and a swing tip descending there would miss its touch-down.
The walkers below set a light deck moving both ways (checked), through touch-downs of both
signs of the first modal coordinate.
"""

from __future__ import annotations

import numpy as np

from hsi_crowd.kernel import engine
from hsi_crowd.model.bridge import TabulatedModes
from hsi_crowd.model.solver import SolverSettings

N_CROWD = 6
SPAN = 20.0  # [m]
STATIONS = np.linspace(0.0, SPAN, 201)  # [m]


def _deck(sign):
    """A light, lively deck of two modes (1.8 and 5.4 Hz, 3000 kg each, 1 % damping): the
    walkers' step frequency excites the first, whose response lifts the deck above its
    rest level; ``sign`` multiplies the first mode's shape."""
    shapes = (tuple(sign * np.sin(np.pi * STATIONS / SPAN)), tuple(np.sin(2.0 * np.pi * STATIONS / SPAN)))
    return TabulatedModes(SPAN, (1.8, 5.4), (3000.0, 3000.0), (0.01, 0.01), tuple(STATIONS), shapes, 2.0, 201)


def test_negating_a_mode_shape_changes_no_result(paper_walker, walker_arrays):
    crowd = walker_arrays(paper_walker, -2.0 - 0.7 * np.arange(N_CROWD), 0.9831, arrival=np.linspace(0, 2, N_CROWD))
    s = SolverSettings(dt=1e-3)
    runs = [
        engine.run_walkers(
            crowd, _deck(sign), SPAN, s, stations=(10.0, 5.0), n_steps=20_000, record_every=5, repair_from=rf
        )
        for sign in (1.0, -1.0)
        for rf in (1, 1 << 40)  # events repaired walker by walker, and located for the whole crowd
    ]
    y1 = runs[0].records.modal_displacement[:, 0]
    # the deck rises above its rest level and sags below it (w = phi_1 y_1, phi_1 > 0 inside the span)
    assert y1.max() > 1e-3 and y1.min() < -1e-3
    for orig, neg in ((runs[0], runs[2]), (runs[1], runs[3])):
        assert np.all(orig.outcomes.n_touchdowns > 20)  # many events on the moving deck
        np.testing.assert_array_equal(neg.records.modal_displacement[:, 0], -orig.records.modal_displacement[:, 0])
        np.testing.assert_array_equal(neg.records.modal_displacement[:, 1:], orig.records.modal_displacement[:, 1:])
        for name in ("n_touchdowns", "final_state", "control_work", "max_grf", "end_time", "step_frequency"):
            np.testing.assert_array_equal(
                np.asarray(getattr(neg.outcomes, name)), np.asarray(getattr(orig.outcomes, name)), err_msg=name
            )
        for name in orig.stations:
            np.testing.assert_array_equal(neg.stations[name], orig.stations[name], err_msg=name)
