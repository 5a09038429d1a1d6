"""The compiled cuboid-box kernel gives the numpy path's boxes (pinhole and fisheye lenses)."""

from __future__ import annotations

import numpy as np
import pytest

from core.fusion import jit
from core.fusion.footprint import _predicted_boxes, cuboid_corners
from core.fusion.mapping import mappings_from_site
from simulation.cameras import default_rigs
from simulation.generate import site_dict
from simulation.layout import default_layout

pytestmark = pytest.mark.skipif(not jit.AVAILABLE, reason="numba not installed (the numpy path is the only one)")


@pytest.mark.parametrize("camera", ["cam1", "cam2", "cam3"])
def test_compiled_boxes_equal_the_numpy_corners_projected(camera: str) -> None:
    rigs = default_rigs()
    mapping = mappings_from_site(site_dict(default_layout(), tuple(rigs)))[camera]
    rng = np.random.default_rng(3)
    n = 400
    centre = rng.uniform(-30, 30, (n, 2))
    heading = rng.uniform(-np.pi, np.pi, n)
    dims = np.column_stack([rng.uniform(3, 12, n), rng.uniform(1.5, 2.6, n), rng.uniform(1.2, 3.5, n)])
    offset = np.array([0.05, 0.0])
    got = _predicted_boxes(mapping.project_world, centre, heading, dims, offset)
    px = mapping.project_world(cuboid_corners(centre + offset, heading, dims).reshape(-1, 3)).reshape(-1, 8, 2)
    want = np.concatenate([px.min(axis=1), px.max(axis=1)], axis=1)
    assert np.array_equal(np.isnan(got), np.isnan(want))
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-9)
