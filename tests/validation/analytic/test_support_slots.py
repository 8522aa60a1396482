"""The crowd's slots ordered by support (hsi_crowd.kernel._kernel, _partition and _keep_split).

In repair mode the kernel keeps the walkers in double support in the first slots and
evaluates the others through the stance leg alone. That is only right if (a) the stance-leg
leaf is the two-leg leaf with ds = 0, to the bit, and (b) the slot bookkeeping moves whole
walkers: every row of a slot, its feet's mode shapes and the slot maps together. The physics
of crowds run this way is checked against the global event scheme and against each walker
alone in test_event_repair.py (those crowds have 6 and 12 walkers, so they run partitioned).
"""

from __future__ import annotations

import numpy as np
import pytest

from hsi_crowd.kernel import _kernel as K


def _random_states(rng, n):
    """Walker states near a walking posture, feet behind and ahead, a moving deck."""
    u = rng.uniform(0.0, 40.0, n)
    return dict(
        u=u,
        z=rng.uniform(0.85, 1.0, n),
        ud=rng.uniform(0.8, 1.6, n),
        zd=rng.uniform(-0.3, 0.3, n),
        xl=u + rng.uniform(-0.4, 0.4, n),
        wl=rng.uniform(-2e-3, 2e-3, n),
        wdl=rng.uniform(-2e-2, 2e-2, n),
        xt=u - rng.uniform(0.0, 0.6, n),
        wt=rng.uniform(-2e-3, 2e-3, n),
        wdt=rng.uniform(-2e-2, 2e-2, n),
        k=rng.uniform(1.5e4, 3e4, n),
        l0=rng.uniform(0.95, 1.05, n),
        c=rng.uniform(100.0, 900.0, n),
        ltd=rng.uniform(0.9, 1.0, n),
        iden=rng.uniform(10.0, 100.0, n),
    )


def test_stance_leg_is_the_two_leg_evaluation_in_single_support_bitwise():
    """With ds = 0 the trailing leg's terms are exact zeros and the damper share is exactly
    1, so the stance-leg leaf must give bitwise the two-leg leaf's force, load, leg length,
    dissipated power, deck power and spring energy (both compiled with the crowd's
    fast-math). A last-digit difference here would make a crowd's result depend on slot
    order through more than the modal-load sum."""
    rng = np.random.default_rng(11)
    s = _random_states(rng, 500)
    for a in range(500):
        stance = [s[q][a] for q in ("u", "z", "ud", "zd", "xl", "wl", "wdl")]
        body = [s[q][a] for q in ("k", "l0", "c")]
        trailing = [s[q][a] for q in ("xt", "wt", "wdt")]
        fx, fz, plz, ptz, L, Lt, pdiss, pdeck, espr = K._legs_crowd(
            *stance, *trailing, *body, 0.0, s["ltd"][a], s["iden"][a]
        )
        sfx, splz, sL, spdiss, spdeck, sespr = K._stance_leg_crowd(*stance, *body)
        assert ptz == 0.0
        assert (sfx, splz, splz, sL, spdiss, spdeck, sespr) == (fx, fz, plz, L, pdiss, pdeck, espr)


def _slots(rng, n, nm, ds):
    """A work array whose every entry names its slot (row r of slot a holds 1000 a + r),
    feet shapes likewise, and slot maps act/pos of a shuffled set of walkers."""
    WS = np.zeros((K.NWS, n + 8))
    for a in range(n):
        WS[:, a] = 1000.0 * a + np.arange(K.NWS)
    WS[K.WS_DS, :n] = ds
    PL = rng.normal(size=(nm, n + 8))
    PT = rng.normal(size=(nm, n + 8))
    act = np.zeros(n + 8, np.int64)
    act[:n] = rng.permutation(n)
    pos = np.full(n + 8, -1, np.int64)
    pos[act[:n]] = np.arange(n)
    return WS, PL, PT, act, pos


def _assert_whole_walkers_moved(before, after, n):
    """Every walker's slot contents (all rows, both feet's shapes) moved together, and
    act/pos still invert each other."""
    WS0, PL0, PT0, act0, _ = before
    WS1, PL1, PT1, act1, pos1 = after
    assert sorted(act1[:n]) == list(range(n))
    np.testing.assert_array_equal(act1[pos1[act1[:n]]], act1[:n])
    col0 = {act0[a]: a for a in range(n)}
    for a in range(n):
        j = act1[a]
        b = col0[j]
        np.testing.assert_array_equal(WS1[:, a], WS0[:, b])
        np.testing.assert_array_equal(PL1[:, a], PL0[:, b])
        np.testing.assert_array_equal(PT1[:, a], PT0[:, b])


@pytest.mark.parametrize("n, frac", [(4, 0.5), (37, 0.3), (100, 0.3), (9, 0.0), (9, 1.0)])
def test_partition_puts_double_support_first_and_moves_whole_walkers(n, frac):
    rng = np.random.default_rng(n)
    ds = (rng.random(n) < frac).astype(float)
    before = _slots(rng, n, 3, ds)
    after = tuple(x.copy() for x in before)
    nds = K._partition(n, *after)
    assert nds == int(ds.sum())
    assert np.all(after[0][K.WS_DS, :nds] == 1.0) and np.all(after[0][K.WS_DS, nds:n] == 0.0)
    _assert_whole_walkers_moved(before, after, n)
    # untouched beyond the walkers (the padding slots)
    np.testing.assert_array_equal(after[0][:, n:], before[0][:, n:])


def test_keep_split_moves_touch_downs_below_the_split_or_reports_no_room():
    """Walkers that touched down above the split (a >= nd) go to single-support slots below
    it; with fewer such slots than touch-downs it says so (the kernel then partitions
    again) and still moves whole walkers."""
    rng = np.random.default_rng(3)
    n, nd = 40, 16
    ds = np.zeros(n)
    ds[:12] = 1.0  # 12 in double support below the split, 4 free slots (12..15)
    ds[[20, 33, 39]] = 1.0  # three touch-downs above it
    before = _slots(rng, n, 3, ds)
    after = tuple(x.copy() for x in before)
    assert K._keep_split(nd, n, *after)
    assert np.all(after[0][K.WS_DS, nd:n] == 0.0)
    assert after[0][K.WS_DS, :nd].sum() == 15.0
    _assert_whole_walkers_moved(before, after, n)
    ds[[21, 22]] = 1.0  # five touch-downs, four free slots
    before = _slots(rng, n, 3, ds)
    after = tuple(x.copy() for x in before)
    assert not K._keep_split(nd, n, *after)
    _assert_whole_walkers_moved(before, after, n)
