"""The compiled tracker loop, assignment solver and banded solve equal their numpy/scipy references."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.linalg import solveh_banded
from scipy.optimize import linear_sum_assignment

from core.fusion import jit
from core.fusion.associate import associate
from core.fusion.mapping import mappings_from_site
from core.fusion.projection import camera_origins, project_detections
from core.tracking import loop_jit
from core.tracking.pipeline import PipelineConfig
from core.tracking.tracker import track_detections, track_observations
from simulation.generate import congested, generate_scene

pytestmark = pytest.mark.skipif(not loop_jit.AVAILABLE, reason="numba not installed (the numpy path is the only one)")


@pytest.mark.parametrize("shape", [(1, 1), (3, 3), (4, 7), (7, 4), (6, 6)])
def test_the_assignment_equals_scipys_also_on_ties(shape: tuple[int, int]) -> None:
    rng = np.random.default_rng(sum(shape))
    for trial in range(200):
        # Small integer costs make many ties; a few "no match" entries as in the tracker.
        cost = rng.integers(0, 4, shape).astype(np.float64) if trial % 2 else rng.normal(size=shape)
        cost[rng.random(shape) < 0.2] = 1e6
        r, c = linear_sum_assignment(cost)
        got_r, got_c = loop_jit.lsap(cost)
        assert np.array_equal(got_r, r), (trial, cost)
        assert np.array_equal(got_c, c), (trial, cost)


def test_the_banded_solve_equals_lapacks() -> None:
    rng = np.random.default_rng(5)
    n, kd = 500, 7
    ab = rng.normal(size=(kd + 1, n)) * 0.2
    ab[0] = 3.0 + rng.random(n)
    b = rng.normal(size=n)
    want = solveh_banded(ab, b, lower=True)
    np.testing.assert_allclose(jit.solveh_banded_lower(ab, b), want, rtol=1e-12, atol=1e-14)
    bad = ab.copy()
    bad[0, 10] = -1.0
    with pytest.raises(ValueError):
        jit.solveh_banded_lower(bad, b)


def test_the_compiled_tracker_gives_the_numpy_trackers_tracks() -> None:
    scene = generate_scene(congested(seed=11, duration_s=20, keep_keypoints=False))
    table, maps, cfg = scene.detections, mappings_from_site(scene.site), PipelineConfig()
    plan = project_detections(table, maps, cfg.projection)
    fused = associate(table, plan, cfg.association)
    origin = camera_origins(table, maps)
    args = (fused, table.t, plan.xy, plan.cov, table.camera, table.cls, table.score, cfg.tracker, None, origin)
    ref = track_detections(*args, jit=False)
    got = track_detections(*args, jit=True)
    assert ref.n_tracks > 20
    assert ref.detection_track is not None
    assert got.detection_track is not None
    assert np.array_equal(got.detection_track, ref.detection_track)
    assert np.array_equal(got.cluster_track, ref.cluster_track)
    assert np.array_equal(got.track_class, ref.track_class)
    assert np.array_equal(got.track_group, ref.track_group)
    # On fused observations (no camera origins) too.
    a, b = track_observations(fused, cfg.tracker, jit=False), track_observations(fused, cfg.tracker, jit=True)
    assert np.array_equal(a.cluster_track, b.cluster_track)
    assert np.array_equal(a.track_class, b.track_class)


def test_a_custom_transform_is_refused_by_the_compiled_loop() -> None:
    scene = generate_scene(congested(seed=11, duration_s=2, keep_keypoints=False))
    table, maps, cfg = scene.detections, mappings_from_site(scene.site), PipelineConfig()
    plan = project_detections(table, maps, cfg.projection)
    fused = associate(table, plan, cfg.association)
    with pytest.raises(ValueError):
        track_observations(fused, cfg.tracker, transform=lambda xy, cov: (xy, cov), jit=True)
