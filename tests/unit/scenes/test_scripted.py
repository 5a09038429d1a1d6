"""The scripted scenes: their truth says what they were designed to say, and the pipeline finds it."""

from __future__ import annotations

import pytest

from core.fusion.detections import concat_tables, table_from_records
from core.fusion.mapping import mappings_from_site
from core.measures import find_conflicts, trajectories_from_frame
from core.tracking.pipeline import run
from simulation.conflict_eval import evaluate_conflicts
from simulation.generate import truth_frame
from simulation.scripted import SCENES, scripted_scene


@pytest.mark.parametrize("name", sorted(SCENES))
def test_each_scripted_scene_s_truth_has_the_conflict_it_was_designed_with_and_nothing_else(name: str) -> None:
    make, designed = SCENES[name]
    table = find_conflicts(trajectories_from_frame(truth_frame(make())))
    assert len(table.overlaps) == 0  # nobody drives into anybody
    assert len(table.needs_look) == 0
    assert len(table.conflicts) == int(designed)


def test_the_left_turn_conflict_is_a_close_call_not_a_collision() -> None:
    make, _ = SCENES["left_turn_conflict"]
    (row,) = find_conflicts(trajectories_from_frame(truth_frame(make()))).conflicts.itertuples()
    assert 1.0 <= row.ttc <= 1.2
    assert 0.0 < row.pet < 1.0


@pytest.mark.slow  # films the scene with the harness's cameras and runs the pipeline
def test_the_pipeline_finds_the_scripted_left_turn_conflict_and_no_other() -> None:
    scene = scripted_scene("left_turn_conflict")
    table = concat_tables(
        [table_from_records(list(scene.records(r.name)), source=f"{r.name}.jsonl", camera=r.name) for r in scene.rigs]
    )
    traj = run(table, mappings_from_site(scene.site)).trajectories
    rep = evaluate_conflicts(scene.truth, traj, scene.site, scene.layout.study_area)
    assert (rep.n_true, rep.n_found, rep.n_matched) == (1, 1, 1)
    assert abs(float(rep.matched["ttc_found"].iloc[0] - rep.matched["ttc_true"].iloc[0])) < 0.2
