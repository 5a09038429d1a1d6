"""End to end on a small generated scene: Detections-file dicts in, trajectories out, scored.

Twenty seconds of the congested scenario (three cameras, one of them a fisheye), run through the
same code as production: records -> table -> projection -> fusion -> tracking -> smoothing.
"""

from __future__ import annotations

import ast
import copy
from pathlib import Path

import numpy as np
import pytest

from core.fusion.detections import concat_tables, table_from_records
from core.fusion.mapping import CalibrationError, mappings_from_site
from core.tracking.pipeline import run, run_chunked
from core.tracking.trajectories import TRAJECTORY_COLUMNS, read_trajectories, write_trajectories
from simulation.evaluate import evaluate
from simulation.generate import Scene, congested, generate_scene, write_scene

pytestmark = pytest.mark.slow  # generates and tracks harness scenes


REPO = Path(__file__).resolve().parents[3]


@pytest.fixture(scope="module")
def scene() -> Scene:
    return generate_scene(congested(seed=11, duration_s=20))


@pytest.fixture(scope="module")
def table(scene: Scene):  # type: ignore[no-untyped-def]
    return concat_tables(
        [table_from_records(list(scene.records(r.name)), source=f"{r.name}.jsonl", camera=r.name) for r in scene.rigs]
    )


def test_the_generator_is_deterministic_by_seed() -> None:
    a, b = (generate_scene(congested(seed=11, duration_s=4)) for _ in range(2))
    np.testing.assert_array_equal(a.detections.box, b.detections.box)
    assert a.truth.equals(b.truth)
    other = generate_scene(congested(seed=12, duration_s=4))
    assert len(other.detections) != len(a.detections) or not np.array_equal(other.detections.box, a.detections.box)


def test_the_scene_has_a_fisheye_a_sync_offset_and_true_trajectories_in_the_design_columns(scene: Scene) -> None:
    assert {c["model"] for c in scene.site["cameras"]} == {"pinhole", "fisheye"}
    starts = [scene.detections.frame_t[scene.detections.frame_camera == i].min() for i in range(3)]
    assert len({round(s * 15 % 1, 3) for s in starts}) > 1  # frames of the cameras are not simultaneous
    assert tuple(scene.truth.columns) == TRAJECTORY_COLUMNS
    assert set(scene.truth["class"]) >= {"person", "car"}


def test_records_give_the_same_table_as_the_generators_columnar_output(scene: Scene, table) -> None:  # type: ignore[no-untyped-def]
    np.testing.assert_allclose(table.ground_px, scene.detections.ground_px, atol=0.01)
    np.testing.assert_array_equal(table.from_ankles, scene.detections.from_ankles)


def test_fusion_beats_the_best_single_camera_and_meets_the_accuracy_targets(scene: Scene, table) -> None:  # type: ignore[no-untyped-def]
    res = run(table, mappings_from_site(scene.site))
    rep = evaluate(scene.truth, table, res.plan, res.fused, res.trajectories, scene.layout.study_area)
    best_camera = max(rep.level(c).f1 for c in ("cam1", "cam2", "cam3"))
    assert max(rep.level(c).recall for c in ("cam1", "cam2", "cam3")) <= 0.8
    assert rep.level("fused").f1 >= best_camera + 0.12
    tracks = rep.level("tracks")
    assert tracks.f1 >= 0.95
    assert tracks.rmse_person_m <= 0.25
    assert tracks.rmse_vehicle_m <= 0.6
    assert rep.tracking["speed RMSE (m/s)"] <= 0.3
    assert rep.tracking["id switches per 10 true tracks"] <= 1.0
    assert rep.tracking["MOTA"] >= 0.9
    assert rep.tracking["mean vehicle footprint IoU"] >= 0.7
    assert set(res.summary["cameras"]) <= {",".join(c) for n in (1, 2, 3) for c in _subsets(n)}
    # Each time step names the cameras that saw the road user then; together they are the track's cameras.
    steps = res.trajectories
    seen = steps["cameras"] != ""
    assert 0.8 <= seen.mean() < 1.0  # most steps are seen; gaps the tracker bridged are not
    union = steps[seen].groupby("track_id")["cameras"].agg(lambda c: ",".join(sorted(set(";".join(c).split(";")))))
    by_track = res.summary.set_index("track_id")["cameras"]
    assert union.to_dict() == by_track[union.index].to_dict()


def _subsets(n: int) -> list[tuple[str, ...]]:
    from itertools import combinations

    return list(combinations(("cam1", "cam2", "cam3"), n))


def test_chunked_processing_with_overlap_gives_the_same_quality(scene: Scene, table) -> None:  # type: ignore[no-untyped-def]
    df, summary, _ = run_chunked(table, mappings_from_site(scene.site), chunk_s=8.0, overlap_s=3.0)
    assert (df["cameras"] != "").mean() >= 0.8  # the cameras of each step survive the stitching
    rep = evaluate(scene.truth, table, None, None, df, scene.layout.study_area)
    assert rep.level("tracks").f1 >= 0.95
    assert rep.tracking["id switches per 10 true tracks"] <= 1.0
    assert len(summary) == df["track_id"].nunique()


def test_a_camera_without_calibration_stops_the_run_before_any_trajectory(scene: Scene, table) -> None:  # type: ignore[no-untyped-def]
    site = copy.deepcopy(scene.site)
    maps = mappings_from_site(site)
    del maps["cam3"]
    with pytest.raises(CalibrationError, match=r"camera 'cam3': has detections \(cam3.jsonl, line 1\)"):
        run(table, maps)


def test_the_scene_is_written_as_site_detections_and_truth_files(scene: Scene, tmp_path: Path) -> None:
    paths = write_scene(scene, tmp_path)
    names = sorted(p.name for p in paths.values())
    assert names == ["cam1.jsonl", "cam2.jsonl", "cam3.jsonl", "site.json", "truth.csv"]
    assert len(paths["cam1"].read_text().splitlines()) == int((scene.detections.frame_camera == 0).sum())
    write_trajectories(scene.truth, tmp_path / "t.csv")
    assert len(read_trajectories(tmp_path / "t.csv")) == len(scene.truth)


def test_the_scene_generator_imports_no_framework() -> None:
    for path in (REPO / "worker" / "scenes").rglob("*.py"):
        tree = ast.parse(path.read_text())
        roots = {a.name.split(".")[0] for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names}
        roots |= {
            n.module.split(".")[0]
            for n in ast.walk(tree)
            if isinstance(n, ast.ImportFrom) and n.module and n.level == 0
        }
        assert not roots & {"django", "celery", "kombu"}, path


def test_vehicle_speeds_smoothed_along_their_headings_beat_the_constant_velocity_ones(scene: Scene, table) -> None:  # type: ignore[no-untyped-def]
    """The last smoothing of a vehicle's motion along its heading (core.tracking.longitudinal): speeds closer
    to the truth than those of the constant-velocity smoothing alone, no sideways velocity, and no vehicle that
    accelerates or turns beyond a vehicle's bounds where the constant-velocity smoothing did not."""
    from dataclasses import replace

    from core.tracking.pipeline import PipelineConfig

    mappings = mappings_from_site(scene.site)
    along = run(table, mappings)
    plain = run(table, mappings, replace(PipelineConfig(), longitudinal=None))
    area = scene.layout.study_area
    rmse_along = evaluate(scene.truth, table, None, None, along.trajectories, area).tracking["speed RMSE (m/s)"]
    rmse_plain = evaluate(scene.truth, table, None, None, plain.trajectories, area).tracking["speed RMSE (m/s)"]
    assert rmse_along < 0.95 * rmse_plain
    df = along.trajectories
    moving = (df["class"] != "person") & (df["speed"] > 2.0)
    travel = np.degrees(np.arctan2(df.loc[moving, "vy"], df.loc[moving, "vx"]))
    slip = np.abs((travel - df.loc[moving, "heading_deg"] + 180.0) % 360.0 - 180.0)
    assert (slip < 1.0).mean() > 0.99
    vehicles = df["class"] != "person"
    assert df.loc[vehicles, "accel"].abs().max() <= max(9.81, plain.trajectories.loc[vehicles, "accel"].abs().max())
