"""The counts harness: true movements from the simulation's lane paths, and counts scored against the truth's."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from core.measures import trajectories_from_frame, zones_from_site
from core.measures.counts import road_users
from simulation.agents import simulate
from simulation.counts_eval import evaluate_counts, simulation_paths, true_movements
from simulation.generate import truth_frame
from simulation.layout import default_layout

pytestmark = pytest.mark.slow  # simulates two minutes of traffic


def _truth(seconds: float = 120.0) -> pd.DataFrame:
    pop = simulate(np.random.default_rng(5), duration_s=seconds, vehicle_rate_per_lane=0.14, pedestrian_rate=0.45)
    return truth_frame(pop)


def test_each_true_vehicle_is_on_the_lane_path_it_drove() -> None:
    truth = _truth(60.0)
    traj = trajectories_from_frame(truth)
    on = true_movements(traj)
    labels = {p.label for p in simulation_paths()}
    assert len(labels) == 12  # 4 approaches × left, through, right
    users, _ = road_users(traj, zones_from_site({"zones": list(default_layout().zones)}), on)
    entered = users[users["kind"] != "pedestrian"]["track_id"].map(traj.track_index).to_numpy()
    known = [int(k) for k in entered if on.track_path[k] >= 0]
    # Those that crossed the stop line are past where their lane's paths part, bar one at the study's end.
    assert len(entered) > 30 and len(known) >= len(entered) - 1
    for k in known:  # the path's turn is the way the track turned: its route, not a neighbour's
        turn = on.paths[int(on.track_path[k])].label.split()[-1]
        heading = np.unwrap(np.radians(traj.heading_deg[traj.rows(k)]))
        change = float(np.degrees(heading[-1] - heading[0]))
        if turn == "through":
            assert abs(change) < 1.0, (k, change)
        elif abs(change) > 45.0:  # seen through most of its turn: the way it turned
            assert (change > 0) == (turn == "left"), (k, turn, change)


def test_on_exact_trajectories_the_counts_meet_the_targets() -> None:
    truth = _truth()
    report = evaluate_counts(truth, truth, {"zones": list(default_layout().zones)}, interval_s=60.0)
    assert report.n_matched > 50
    assert report.accuracy >= 0.95
    assert report.cells["ok"].all()
    assert report.crossings["ok"].all() and report.crossings["true"].sum() > 10
