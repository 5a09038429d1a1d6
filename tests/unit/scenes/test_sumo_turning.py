"""The SUMO comparison of turning TTC (bench/sumo_turning.py) on one scene: skipped without SUMO installed.

Only ``pip install -r requirements-sumo.txt`` brings SUMO; CI does not, so this test skips there.
"""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path
from types import ModuleType

import numpy as np
import pytest

pytestmark = pytest.mark.slow

BENCH = Path(__file__).resolve().parents[3] / "bench" / "sumo_turning.py"


def _bench() -> ModuleType:
    pytest.importorskip("traci")
    pytest.importorskip("sumo")
    spec = importlib.util.spec_from_file_location("sumo_turning", BENCH)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules["sumo_turning"] = module  # dataclasses look their module up by name
    spec.loader.exec_module(module)
    return module


def test_left_turn_collision_course_along_the_path_agrees_with_sumo(tmp_path: Path) -> None:
    """The opposing left turn on a collision course: SUMO's SSM sees the collision, its TTC curve before it is
    within 0.3 s of ours along the true paths (issue 14's target), and ours types the pair ``left_turn``."""
    st = _bench()
    from core.measures import trajectories_from_frame, zones_from_site
    from simulation.counts_eval import true_movements
    from simulation.generate import truth_frame
    from simulation.layout import default_layout

    net = st.write_network(tmp_path)
    truth = truth_frame(st.left_turn(1.0)())
    sumo, worst_dv = st.run_sumo(truth, net, tmp_path)
    assert worst_dv < 0.05  # the replay: SUMO's speeds are the truth's
    traj = trajectories_from_frame(truth)
    zones = zones_from_site({"zones": list(default_layout().zones)})
    ours = st.our_pairs(traj, zones, "movement", true_movements(traj))[(0, 1)]
    assert sumo[(0, 1)].min_ttc == 0.0 and ours.min_ttc == 0.0
    assert ours.conflict_type == "left_turn"
    gap = st.curve_gap(ours, sumo[(0, 1)])
    assert gap.n >= 0.9 * gap.n_sumo and gap.max_abs < 0.3
    assert np.isfinite(gap.bias)
