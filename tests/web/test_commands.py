"""Command-line entries for calibration, run in-process as a batch user would."""

from __future__ import annotations

import json
from io import StringIO
from pathlib import Path

import cv2
import numpy as np
import pytest
from django.core.management import call_command
from django.core.management.base import CommandError

from tests.conftest import OPENCV_DATA
from tests.scene_factory import HEIGHT, PLAN_POINTS, WIDTH, project


def test_calibrate_intrinsics_on_the_published_photos_agrees_within_one_percent(tmp_path: Path) -> None:
    if not (OPENCV_DATA / "left01.jpg").exists():
        pytest.skip("Debian package opencv-doc is not installed")
    out, camera_file = StringIO(), tmp_path / "cam.json"
    call_command(
        "calibrate_intrinsics",
        "--images",
        str(OPENCV_DATA / "left[0-9][0-9].jpg"),
        "--board",
        "9x6",
        "--square",
        "0.025",
        "--out",
        str(camera_file),
        stdout=out,
    )
    result = json.loads(out.getvalue())
    storage = cv2.FileStorage(str(OPENCV_DATA / "left_intrinsics.yml"), cv2.FILE_STORAGE_READ)
    published = storage.getNode("camera_matrix").mat()
    assert result["fx"] == pytest.approx(published[0, 0], rel=0.01)
    assert result["fy"] == pytest.approx(published[1, 1], rel=0.01)
    assert result["cx"] == pytest.approx(published[0, 2], rel=0.01)
    assert result["cy"] == pytest.approx(published[1, 2], rel=0.01)
    assert result["rms"] < 0.5
    assert len(result["dist"]) == 5
    assert json.loads(camera_file.read_text())["image_size"] == [640, 480]


def test_calibrate_intrinsics_without_a_board_in_any_photo_fails_clearly(tmp_path: Path) -> None:
    for i in range(3):
        cv2.imwrite(str(tmp_path / f"blank{i}.png"), np.full((480, 640), 128, np.uint8))
    with pytest.raises(CommandError, match=r"(?i)corners|checkerboard"):
        call_command("calibrate_intrinsics", "--images", str(tmp_path / "*.png"))
    with pytest.raises(CommandError, match="No files match"):
        call_command("calibrate_intrinsics", "--images", str(tmp_path / "*.jpg"))


def test_fit_homography_prints_the_fit_and_each_pairs_error(tmp_path: Path) -> None:
    image = project(PLAN_POINTS)
    site = {
        "name": "T",
        "cameras": [
            {
                "name": "cam1",
                "image_size": [WIDTH, HEIGHT],
                "point_pairs": [
                    {"image": list(map(float, i)), "plan": list(map(float, p))}
                    for i, p in zip(image, PLAN_POINTS, strict=True)
                ],
            }
        ],
    }
    path = tmp_path / "site.json"
    path.write_text(json.dumps(site))
    out = StringIO()
    call_command("fit_homography", "--site", str(path), "--camera", "cam1", stdout=out)
    report = json.loads(out.getvalue())
    assert report["rms_m"] < 1e-6
    assert len(report["pairs"]) == len(PLAN_POINTS)
    assert all(p["inlier"] for p in report["pairs"])
    with pytest.raises(CommandError, match=r"No camera 'cam9'.*it has: cam1"):
        call_command("fit_homography", "--site", str(path), "--camera", "cam9")


def _crossing_csv(path: Path) -> None:
    """A car brakes hard (7 m/s² from t = 2.4 s) and stops short of a pedestrian crossing its lane (min TTC
    about 0.6 s: a serious near miss; a course that ends in contact is an overlap, not a conflict)."""
    from tests.unit.measures.scenes import braking_near_miss

    braking_near_miss(2.4, 7.0).to_csv(path, index=False)


def test_the_conflicts_command_finds_a_pedestrian_conflict_in_a_trajectories_file(tmp_path: Path) -> None:
    import pandas as pd

    tracks, out, summary = tmp_path / "tracks.csv", tmp_path / "conflicts.csv", tmp_path / "summary.csv"
    _crossing_csv(tracks)
    stdout = StringIO()
    call_command(
        "conflicts", "--trajectories", str(tracks), "--out", str(out), "--summary", str(summary), stdout=stdout
    )
    conflicts = pd.read_csv(out)
    assert len(conflicts) == 1
    assert conflicts.loc[0, "conflict_type"] == "pedestrian"
    assert conflicts.loc[0, "severity"] == "serious"
    assert conflicts.loc[0, "ttc"] < 1.0
    assert list(conflicts.columns[:12]) == [
        "t_min_ttc",
        "x",
        "y",
        "conflict_type",
        "first_id",
        "second_id",
        "ttc",
        "pet",
        "max_s",
        "delta_s",
        "dr",
        "max_d",
    ]
    assert summary.exists()
    assert "1 conflicts (1 serious)" in stdout.getvalue()
    # The two other lists are written beside it, empty here, in the same columns plus the reason.
    for name in ("needs_look.csv", "overlaps.csv"):
        listed = pd.read_csv(tmp_path / name)
        assert listed.empty
        assert list(listed.columns[: len(conflicts.columns)]) == list(conflicts.columns)
        assert listed.columns[len(conflicts.columns)] == "reason"
    assert "0 that need a look" in stdout.getvalue()


def test_the_conflicts_command_warns_of_short_tracks_and_analyses_them_with_min_track_0(tmp_path: Path) -> None:
    import pandas as pd

    tracks, out = tmp_path / "tracks.csv", tmp_path / "conflicts.csv"
    _crossing_csv(tracks)
    df = pd.read_csv(tracks)
    df = df[(df["track_id"] == 2) | df["t"].between(2.4, 3.0)]  # the car tracked for 0.6 s only
    df.to_csv(tracks, index=False)
    stdout, stderr = StringIO(), StringIO()
    call_command("conflicts", "--trajectories", str(tracks), "--out", str(out), stdout=stdout, stderr=stderr)
    assert len(pd.read_csv(out)) == 0
    assert "not analysed (tracks 1)" in stderr.getvalue()
    call_command("conflicts", "--trajectories", str(tracks), "--out", str(out), "--min-track", "0", stdout=stdout)
    assert len(pd.read_csv(out)) == 1


def test_the_conflicts_command_measures_a_queued_car_along_its_lane_unless_told_to_take_the_file_headings(
    tmp_path: Path,
) -> None:
    import pandas as pd

    from tests.unit.measures.scenes import queued_car_turned_off_its_lane

    tracks, out = tmp_path / "tracks.csv", tmp_path / "conflicts.csv"
    queued_car_turned_off_its_lane().to_csv(tracks, index=False)
    look = tmp_path / "needs_look.csv"
    call_command("conflicts", "--trajectories", str(tracks), "--out", str(out), stdout=StringIO())
    assert pd.read_csv(out).empty and pd.read_csv(look).empty
    call_command("conflicts", "--trajectories", str(tracks), "--out", str(out), "--file-headings", stdout=StringIO())
    flagged = pd.concat([pd.read_csv(out), pd.read_csv(look), pd.read_csv(tmp_path / "overlaps.csv")])
    assert sorted(flagged[["first_id", "second_id"]].iloc[0]) == [4, 5]


def test_the_conflicts_command_names_the_bad_rows_of_a_trajectories_file(tmp_path: Path) -> None:
    import pandas as pd

    tracks = tmp_path / "tracks.csv"
    _crossing_csv(tracks)
    df = pd.read_csv(tracks)
    df.loc[5, "x"] = float("nan")
    df.to_csv(tracks, index=False)
    with pytest.raises(CommandError, match=r"line 7"):
        call_command("conflicts", "--trajectories", str(tracks), "--out", str(tmp_path / "c.csv"))


@pytest.mark.slow  # runs the pipeline on a generated scene
def test_analyze_turns_a_scenes_detections_and_site_file_into_trajectories_and_conflicts(tmp_path: Path) -> None:
    import pandas as pd

    from simulation import congested, generate_scene, write_scene

    files = write_scene(generate_scene(congested(seed=11, duration_s=15.0)), tmp_path / "scene")
    cameras = [name for name in files if name not in ("site", "truth")]
    args = ["analyze", "--site", str(files["site"]), "--out", str(tmp_path / "out")]
    for name in cameras:
        args += ["--detections", f"{name}={files[name]}"]
    stdout = StringIO()
    call_command(*args, stdout=stdout)
    trajectories = pd.read_csv(tmp_path / "out" / "trajectories.csv")
    assert trajectories["track_id"].nunique() > 10
    assert not trajectories["heading_deg"].isna().any()
    for name in ("conflicts.csv", "needs_look.csv", "overlaps.csv", "summary.csv"):
        assert (tmp_path / "out" / name).exists(), name
    movements = json.loads((tmp_path / "out" / "movements.json").read_text())
    assert movements["version"] == 1
    # The tracker says which cameras saw each road user at each step; the conflicts name them.
    assert trajectories["cameras"].notna().mean() > 0.8
    assert "road users" in stdout.getvalue()
    with pytest.raises(CommandError, match="no camera nope"):
        call_command(
            "analyze",
            "--site",
            str(files["site"]),
            "--detections",
            f"nope={files[cameras[0]]}",
            "--out",
            str(tmp_path / "x"),
        )


@pytest.mark.slow  # runs the pipeline on a generated scene
def test_analyze_cuts_the_recording_into_the_settings_tracking_chunks(tmp_path: Path, settings, monkeypatch) -> None:
    from simulation import congested, generate_scene, write_scene
    from worker.management.commands import analyze

    settings.TRACKING_CHUNK_SECONDS, settings.TRACKING_OVERLAP_SECONDS = 8.0, 2.0
    used: list[tuple[float, float]] = []

    def spy(*args, chunk_s: float, overlap_s: float, **kwargs):
        used.append((chunk_s, overlap_s))
        return real(*args, chunk_s=chunk_s, overlap_s=overlap_s, **kwargs)

    real = analyze.run_chunked
    monkeypatch.setattr(analyze, "run_chunked", spy)
    files = write_scene(generate_scene(congested(seed=11, duration_s=15.0)), tmp_path / "scene")
    args = ["analyze", "--site", str(files["site"]), "--out", str(tmp_path / "out")]
    for name in (name for name in files if name not in ("site", "truth")):
        args += ["--detections", f"{name}={files[name]}"]
    call_command(*args, stdout=StringIO())
    assert used == [(8.0, 2.0)]
    assert (tmp_path / "out" / "trajectories.csv").exists()


@pytest.mark.django_db
def test_import_clips_puts_each_file_on_the_camera_its_name_names_and_validates_it_with_now(
    tmp_path: Path, study
) -> None:
    from tests.video_factory import write_clip
    from video_ingest.models import Clip

    folder = tmp_path / "footage"
    folder.mkdir()
    write_clip(folder / "CAM2-morning.avi")
    write_clip(folder / "unnamed.avi")
    stdout, stderr = StringIO(), StringIO()
    call_command("import_clips", str(folder), "--study", str(study.pk), "--now", stdout=stdout, stderr=stderr)
    clip = Clip.objects.get(study=study)
    assert clip.camera.name == "cam2"
    assert clip.status == Clip.Status.VALID
    assert "skipped unnamed.avi: no single camera name in the file name" in stderr.getvalue()
    assert f"imported CAM2-morning.avi as clip {clip.pk} (camera cam2)" in stdout.getvalue()
    assert ": succeeded" in stdout.getvalue()


@pytest.mark.django_db
def test_import_clips_with_camera_puts_every_file_on_it_and_refuses_an_unknown_one(tmp_path: Path, study) -> None:
    from tests.video_factory import write_clip
    from video_ingest.models import Clip

    folder = tmp_path / "footage"
    folder.mkdir()
    write_clip(folder / "a.avi")
    write_clip(folder / "b.avi")
    with pytest.raises(CommandError, match=r"Main & 1st has no camera 'cam9' \(it has: cam1, cam2, cam3\)"):
        call_command("import_clips", str(folder), "--study", str(study.pk), "--camera", "cam9")
    call_command("import_clips", str(folder), "--study", str(study.pk), "--camera", "cam3", stdout=StringIO())
    assert sorted(Clip.objects.filter(study=study).values_list("camera__name", flat=True)) == ["cam3", "cam3"]
    with pytest.raises(CommandError, match="There is no study 999999"):
        call_command("import_clips", str(folder), "--study", "999999")


def test_the_conflicts_command_names_conflicts_by_a_movements_file_and_refuses_a_bad_one(tmp_path: Path) -> None:
    import pandas as pd

    from core.measures import MovementPath, SiteMovements, movements_to_json
    from tests.unit.measures.scenes import rear_end

    tracks, out, movements = tmp_path / "tracks.csv", tmp_path / "conflicts.csv", tmp_path / "movements.json"
    pd.concat(rear_end(1, 0.0, 1.0), ignore_index=True).to_csv(tracks, index=False)
    lane = MovementPath("Main St EB", "EB through", np.column_stack([np.arange(-10.0, 150.0), np.zeros(160)]), 1.0, 5)
    movements.write_text(json.dumps(movements_to_json(SiteMovements((lane,), np.zeros(0, np.int64)), [])))
    call_command("conflicts", "--trajectories", str(tracks), "--out", str(out), stdout=StringIO())
    assert pd.read_csv(out)["first_movement"].tolist() == ["EB through"]  # the label: no movement learned
    call_command("conflicts", "--trajectories", str(tracks), "--out", str(out), "--movements", str(movements),
                 stdout=StringIO())  # fmt: skip
    row = pd.read_csv(out).iloc[0]
    assert (row["first_movement"], row["second_movement"]) == ("Main St EB", "Main St EB")
    movements.write_text("{}")
    with pytest.raises(CommandError, match="not a movements file"):
        call_command("conflicts", "--trajectories", str(tracks), "--out", str(out), "--movements", str(movements))


def test_the_conflicts_command_writes_a_hostile_zone_name_spreadsheet_safe(tmp_path: Path) -> None:
    import pandas as pd

    tracks, out = tmp_path / "tracks.csv", tmp_path / "conflicts.csv"
    _crossing_csv(tracks)
    hostile = '=HYPERLINK("http://evil.example","Crosswalk")'
    site = tmp_path / "site.json"
    area = [[-1000.0, -1000.0], [1000.0, -1000.0], [1000.0, 1000.0], [-1000.0, 1000.0]]
    site.write_text(json.dumps({"zones": [{"name": hostile, "kind": "crosswalk", "polygon": area}]}))
    call_command("conflicts", "--trajectories", str(tracks), "--site", str(site), "--out", str(out), stdout=StringIO())
    conflicts = pd.read_csv(out, keep_default_na=False)
    assert conflicts["zone"].tolist() == ["'" + hostile]
    assert conflicts.loc[0, "ttc"] < 1.0  # numbers as they were
