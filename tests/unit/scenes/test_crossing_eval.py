"""The harness's crossings truth: pedestrians who cross off the crosswalk at designed regions and wait at the
kerb a known time; the definitions of core.behaviour recover the design on the true tracks; the existing scenes'
pedestrians are unchanged draw for draw (simulation.pedestrians, simulation.crossing_eval)."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from core.behaviour import hot_spots, study_crossings
from core.measures import trajectories_from_frame, zones_from_site
from simulation.crossing_eval import crossing_scene, recovered_regions, score
from simulation.pedestrians import CROSSING_REGIONS, simulate_crossers, simulate_pedestrians

pytestmark = pytest.mark.slow  # films two minutes of traffic


def test_logging_the_design_changes_no_walk() -> None:
    kwargs = {"t_start": -60.0, "t_end": 60.0, "fps": 15.0, "rate": 0.45, "group_mean": 2.0}
    plain = simulate_pedestrians(np.random.default_rng(7), **kwargs)
    log: list = []
    logged = simulate_pedestrians(np.random.default_rng(7), **kwargs, log=log)
    assert plain[0] == logged[0] and len(log) == len(logged[1])
    for a, b in zip(plain[1], logged[1], strict=True):
        for x, y in zip(a, b, strict=True):
            np.testing.assert_array_equal(x, y)
    crossing = [d for d in log if d is not None]
    assert crossing and {d.kind for d in crossing} == {"crosswalk"}
    assert any(d.wait_s > 1.0 for d in crossing)  # some wait for the walk signal


def test_crossers_take_the_regions_in_turn_and_half_wait() -> None:
    _, walks, designs = simulate_crossers(np.random.default_rng(3), t_start=0.0, t_end=400.0, fps=15.0, rate=0.1)
    assert len(walks) == len(designs) > 20
    counts = pd.Series([d.region for d in designs]).value_counts()
    assert set(counts.index) == {r.name for r in CROSSING_REGIONS} and counts.max() - counts.min() <= 1
    waits = np.array([d.wait_s for d in designs])
    assert 0.3 < np.mean(waits > 0) < 0.7 and waits[waits > 0].min() >= 2.0 and waits.max() <= 10.0


@pytest.fixture(scope="module")
def scene():
    return crossing_scene(5, 120.0, crosser_rate=0.3)


def test_the_definitions_recover_the_design_on_the_true_tracks(scene) -> None:
    sc, truth = scene
    assert set(truth["kind"]) == {"crosswalk", "near", "away"}
    on_truth = study_crossings(trajectories_from_frame(sc.truth), zones_from_site(sc.site))
    identity = sc.truth[["track_id", "t"]].assign(true_id=sc.truth["track_id"])
    report = score(truth, on_truth, identity, "truth")
    assert report.recall == 1.0 and report.accuracy == 1.0
    assert report.direction_right == report.direction_n
    assert abs(report.wait_bias_s) < 0.4 and report.wait_mae_s < 0.4  # about w - 0.3 s (docs)


def test_a_hot_spot_far_from_every_region_is_a_false_one(scene) -> None:
    sc, _ = scene
    found = study_crossings(trajectories_from_frame(sc.truth), zones_from_site(sc.site))
    spots, _ = hot_spots(found)
    regions, false = recovered_regions(spots)
    assert false == 0 and len(regions) == len(CROSSING_REGIONS)
    moved = found.assign(x_start=found["x_start"] + 30.0, x_end=found["x_end"] + 30.0)
    _, false_moved = recovered_regions(hot_spots(moved)[0])
    assert false_moved == len(hot_spots(moved)[0]) > 0
