"""Activity maps: known sums and fields, additivity over studies, the results file, the empty case."""

from __future__ import annotations

import io

import numpy as np
import pytest

from core.behaviour.activity import ActivityConfig, ActivitySummary, arrows, combine, summarise


def _walk(x0: float, y: float, vx: float, n: int) -> tuple[np.ndarray, ...]:
    t = np.arange(n) * 0.5
    return x0 + vx * t, np.full(n, y), np.full(n, vx), np.zeros(n)


def test_a_waiting_pedestrian_is_dwell_time_at_their_spot() -> None:
    s = summarise(np.full(20, 3.5), np.full(20, -2.5), np.zeros(20), np.zeros(20), dt=0.5, seconds=3600.0)
    occ, dwell, moving = s.sums[0], s.sums[1], s.sums[2]
    assert occ.sum() == pytest.approx(10.0) and dwell.sum() == pytest.approx(10.0) and moving.sum() == 0
    iy, ix = np.unravel_index(np.argmax(dwell), dwell.shape)
    xs, ys = s.centres()
    assert (xs[ix], ys[iy]) == (3.5, -2.5)
    f = s.fields()
    assert np.nanmax(f["dwell_per_h"]) == pytest.approx(dwell.max())  # one hour of study
    assert np.isnan(f["speed"]).all()  # nobody moved: no direction, no speed


def test_walking_east_gives_direction_speed_and_coherence() -> None:
    s = summarise(*_walk(-10.0, 0.2, 1.2, 40), dt=0.5, seconds=20.0)
    f = s.fields(ActivityConfig(min_weight=0.1))
    ok = np.isfinite(f["speed"])
    assert ok.any()
    assert np.allclose(f["speed"][ok], 1.2)
    assert np.allclose((f["direction_deg"][ok] + 180) % 360 - 180, 0.0, atol=1e-6)
    assert np.allclose(f["coherence"][ok], 1.0)
    a = arrows(s, every=2, config=ActivityConfig(min_weight=0.1))
    assert a.shape[1] == 5 and np.allclose(a[:, 3], 0.0) and (a[:, 2] > 0).all()


def test_opposite_flows_cancel_in_direction_but_not_in_speed() -> None:
    east, west = _walk(-10.0, 0.5, 1.0, 40), _walk(10.0, 0.5, -1.0, 40)
    both = [np.r_[a, b] for a, b in zip(east, west, strict=True)]
    f = summarise(*both, dt=0.5, seconds=20.0).fields(ActivityConfig(min_weight=0.1))
    ok = np.isfinite(f["coherence"])
    centre = ok & (np.abs(summarise(*both, dt=0.5, seconds=20.0).centres()[0])[None, :] < 5)
    assert np.allclose(f["coherence"][centre], 0.0, atol=1e-6) and np.allclose(f["speed"][ok], 1.0)


def test_summaries_add_up_to_the_summary_of_all_studies() -> None:
    a = _walk(-10.0, 0.2, 1.2, 40)
    b = _walk(30.0, 25.0, -0.8, 60)
    sa, sb = summarise(*a, dt=0.5, seconds=100.0), summarise(*b, dt=0.5, seconds=200.0)
    together = summarise(*[np.r_[p, q] for p, q in zip(a, b, strict=True)], dt=0.5, seconds=300.0)
    added = combine([sa, sb])
    assert added.studies == 2 and added.seconds == 300.0
    assert (added.ix0, added.iy0) == (together.ix0, together.iy0)
    np.testing.assert_allclose(added.sums, together.sums, atol=1e-9)
    np.testing.assert_allclose((sa + sb).sums, added.sums)


def test_results_file_round_trip_and_empty() -> None:
    s = summarise(*_walk(0.0, 0.0, 1.0, 10), dt=0.5, seconds=5.0)
    buf = io.BytesIO()
    s.save(buf)
    buf.seek(0)
    with np.load(buf) as arrays:
        back = ActivitySummary.from_npz(arrays)
    assert (back.ix0, back.iy0, back.seconds) == (s.ix0, s.iy0, 5.0)
    np.testing.assert_allclose(back.sums, s.sums, rtol=1e-6, atol=1e-6)
    with pytest.raises(ValueError):
        ActivitySummary.from_npz({"meta": np.zeros(6), "sums": s.sums})
    empty = summarise(np.zeros(0), np.zeros(0), np.zeros(0), np.zeros(0), dt=0.5, seconds=60.0)
    assert empty.sums.size == 0 and combine([empty]).seconds == 60.0
    assert combine([]).studies == 0 and arrows(combine([])).shape == (0, 5)
    with pytest.raises(ValueError):
        combine([s, summarise(*_walk(0.0, 0.0, 1.0, 10), dt=0.5, seconds=5.0, config=ActivityConfig(cell_m=2.0))])
