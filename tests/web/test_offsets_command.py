"""``manage.py offsets`` (the offsets file from detections files) and ``analyze --video
CAMERA=FILE@OFFSET[,DRIFTs/h]``."""

from __future__ import annotations

import json
from io import StringIO
from pathlib import Path

import pytest
from django.core.management import call_command
from django.core.management.base import CommandError

from core.fusion.offsets_file import read_offsets
from core.fusion.stamps import stamp_times
from tests.scene_factory import HEIGHT, PLAN_POINTS, WIDTH, project
from worker.management.commands.analyze import video_specs


@pytest.fixture(scope="module")
def scene_files(tmp_path_factory) -> dict[str, Path]:
    from simulation import congested, generate_scene, write_scene

    return write_scene(generate_scene(congested(seed=11, duration_s=15.0)), tmp_path_factory.mktemp("scene"))


def _shifted(source: Path, target: Path, seconds: float) -> Path:
    """The detections file with every frame stamped ``seconds`` later (a typed offset that is wrong by that)."""
    lines = []
    for line in source.read_text().splitlines():
        record = json.loads(line)
        record["t"] = round(record["t"] + seconds, 6)
        lines.append(json.dumps(record))
    target.write_text("\n".join(lines) + "\n")
    return target


@pytest.mark.slow  # generates a scene
def test_offsets_finds_a_half_second_typed_wrong_and_writes_the_offsets_file(scene_files, tmp_path: Path) -> None:
    # The harness's cam2 starts at 0.37 s with its stamps 20 ms late (0.39); typed half a second late: 0.89.
    wrong = _shifted(scene_files["cam2"], tmp_path / "cam2.jsonl", 0.5)
    out = tmp_path / "offsets.json"
    stdout = StringIO()
    call_command(
        "offsets", "--site", str(scene_files["site"]), "--detections", f"cam1={scene_files['cam1']}",
        "--detections", f"cam2={wrong}", "--detections", f"cam3={scene_files['cam3']}", "--out", str(out),
        stdout=stdout,
    )  # fmt: skip
    doc = read_offsets(out)
    assert doc.reference == "cam1"
    cam2, cam3 = doc.cameras["cam2"], doc.cameras["cam3"]
    assert cam2.typed_offset_s == pytest.approx(0.89, abs=1e-3)
    assert cam2.offset_s == pytest.approx(0.37, abs=1 / 15)  # within a frame of the true start (15 fps)
    assert cam2.confidence >= 0.5
    assert cam3.offset_s == pytest.approx(1.02, abs=1 / 15)
    assert "more than a frame" in stdout.getvalue() and "cam2: offset 0.3" in stdout.getvalue()
    # The reference camera can be chosen: cam2's clock kept, cam1 is then half a second early.
    call_command(
        "offsets", "--site", str(scene_files["site"]), "--detections", f"cam1={scene_files['cam1']}",
        "--detections", f"cam2={wrong}", "--reference", "cam2", "--out", str(out), stdout=StringIO(),
    )  # fmt: skip
    turned = read_offsets(out)
    assert turned.reference == "cam2"
    assert turned.cameras["cam1"].offset_s == pytest.approx(0.52, abs=1 / 15)


@pytest.mark.slow  # generates a scene
def test_offsets_refuses_what_it_cannot_use_with_a_clear_message(scene_files, tmp_path: Path) -> None:
    site, cam1, cam2 = str(scene_files["site"]), scene_files["cam1"], scene_files["cam2"]
    out = str(tmp_path / "o.json")
    cases = [
        (["--detections", f"cam1={cam1}"], "at least two cameras"),
        (["--detections", f"cam1={cam1}", "--detections", f"cam9={cam2}"], "no camera cam9"),
        (["--detections", f"cam1={cam1}", "--detections", f"cam2={cam2}", "--reference", "cam3"], "--reference cam3"),
        (["--detections", f"cam1={cam1}", "--detections", "cam2"], "write CAMERA=PATH"),
        (["--detections", f"cam1={cam1}", "--detections", f"cam2={cam2}", "--max-offset", "0"], "--max-offset"),
        (["--detections", f"cam1={cam1}", "--detections", f"cam2={tmp_path / 'none.jsonl'}"], "no such"),
    ]
    for extra, message in cases:
        with pytest.raises(CommandError, match=message.replace("-", r"\-")):
            call_command("offsets", "--site", site, *extra, "--out", out, stdout=StringIO())
    bad_site = tmp_path / "site.json"
    bad_site.write_text("{")
    with pytest.raises(CommandError, match="Cannot read the site file"):
        call_command("offsets", "--site", str(bad_site), "--detections", f"cam1={cam1}", "--detections",
                     f"cam2={cam2}", "--out", out)  # fmt: skip


@pytest.mark.parametrize(
    "value",
    ["cam1=clip.avi@soon", "cam1=clip.avi@nan", "cam1=clip.avi@inf", "cam1=@0.5", "cam1=clip.avi@", "cam1=a@b.avi"],
)
def test_analyze_refuses_a_bad_video_offset_with_the_syntax(value: str, tmp_path: Path) -> None:
    site = tmp_path / "site.json"
    site.write_text(json.dumps({"name": "T", "cameras": [{"name": "cam1"}]}))
    with pytest.raises(CommandError, match=r"CAMERA=FILE@OFFSET.*e\.g\. --video cam1=clip\.mp4@0\.39"):
        call_command("analyze", "--site", str(site), "--video", value, "--out", str(tmp_path / "out"))


@pytest.mark.parametrize(
    ("value", "want"),
    [
        ("cam1=clip.avi", ("clip.avi", 0.0, 0.0)),
        ("cam1=clip.avi@0.39", ("clip.avi", 0.39, 0.0)),
        ("cam1=clip.avi@0.39,-1.5s/h", ("clip.avi", 0.39, -1.5)),
        ("cam1=clip.avi@-2.5,+2s/h", ("clip.avi", -2.5, 2.0)),
        ("cam1=clip.avi@-2.5,-60s/h", ("clip.avi", -2.5, -60.0)),
        ("cam1=a,b@c.avi@0,0.25s/h", ("a,b@c.avi", 0.0, 0.25)),  # commas and an @ in the name: the last @ counts
    ],
)
def test_a_video_is_given_with_its_offset_and_drift(value: str, want: tuple[str, float, float]) -> None:
    assert video_specs([value]) == {"cam1": (Path(want[0]), want[1], want[2])}


@pytest.mark.parametrize(
    "value",
    ["cam1=clip.avi@0,39", "cam1=clip.avi@0.39,2", "cam1=clip.avi@0.39,", "cam1=clip.avi@0.39,nans/h",
     "cam1=clip.avi@0.39,infs/h", "cam1=clip.avi@0.39,61s/h", "cam1=clip.avi@0.39,-1e9s/h", "cam1=clip.avi@0.39,s/h",
     "cam1=clip.avi@0.39,1.5s/h,2s/h"],
)  # fmt: skip
def test_analyze_refuses_a_bad_video_drift_with_the_syntax(value: str, tmp_path: Path) -> None:
    site = tmp_path / "site.json"
    site.write_text(json.dumps({"name": "T", "cameras": [{"name": "cam1"}]}))
    with pytest.raises(
        CommandError, match=r"CAMERA=FILE@OFFSET,DRIFTs/h.*within ±60.*e\.g\. --video cam1=clip\.mp4@0\.39,-1\.5s/h"
    ):
        call_command("analyze", "--site", str(site), "--video", value, "--out", str(tmp_path / "out"))
    assert not (tmp_path / "out" / "cam1.detections.jsonl").exists()  # refused before any detection


@pytest.mark.parametrize(("option", "value"), [("--drift", "nan"), ("--drift", "61"), ("--offset", "inf")])
def test_detect_refuses_a_clock_that_is_not_a_finite_number_in_range(option: str, value: str, tmp_path: Path) -> None:
    with pytest.raises(CommandError, match=f"{option} .*finite number within"):
        call_command("detect", "--video", "clip.avi", "--camera", "cam1", option, value, "--out", str(tmp_path / "o"))


@pytest.mark.slow  # runs the models on three frames
def test_analyze_stamps_a_videos_detections_with_its_negative_offset(demo_clip: Path, tmp_path: Path) -> None:
    image = project(PLAN_POINTS)
    pairs = [
        {"image": list(map(float, i)), "plan": list(map(float, p))} for i, p in zip(image, PLAN_POINTS, strict=True)
    ]
    site = tmp_path / "site.json"
    site.write_text(json.dumps({"name": "T", "cameras": [{"name": "cam1", "image_size": [WIDTH, HEIGHT],
                                                           "point_pairs": pairs}]}))  # fmt: skip
    out = tmp_path / "out"
    call_command(
        "analyze", "--site", str(site), "--video", f"cam1={demo_clip}@-2.5", "--stride", "100", "--out", str(out),
        stdout=StringIO(), stderr=StringIO(),
    )  # fmt: skip
    records = [json.loads(line) for line in (out / "cam1.detections.jsonl").read_text().splitlines()]
    assert [(r["frame"], r["t"]) for r in records] == [(0, -2.5), (100, 7.5), (200, 17.5)]
    assert (out / "trajectories.csv").exists()
    # With a drift: each of the clip's seconds is 1.01 s of the study clock (36 s/h; core.clock.stamp_times).
    call_command(
        "analyze", "--site", str(site), "--video", f"cam1={demo_clip}@-2.5,36s/h", "--stride", "100", "--out",
        str(out), stdout=StringIO(), stderr=StringIO(),
    )  # fmt: skip
    records = [json.loads(line) for line in (out / "cam1.detections.jsonl").read_text().splitlines()]
    assert [(r["frame"], r["t"]) for r in records] == [(0, -2.5), (100, 7.6), (200, 17.7)]


@pytest.mark.slow  # generates a scene
def test_offsets_reads_the_drift_a_file_was_stamped_with(scene_files, tmp_path: Path) -> None:
    # cam2's file stamped by a clock drifting 3 s/h (core.fusion.stamps.stamp_times): read as typed, against the
    # camera's rate (--fps; without it the file's own rate is the camera's, and the drift cannot be told from it).
    lines = []
    for line in scene_files["cam2"].read_text().splitlines():
        record = json.loads(line)
        record["t"] = round(float(stamp_times(record["frame"], 0.39, 15.0, 3.0)), 6)
        lines.append(json.dumps(record))
    drifting = tmp_path / "cam2.jsonl"
    drifting.write_text("\n".join(lines) + "\n")
    out, stdout = tmp_path / "offsets.json", StringIO()
    call_command(
        "offsets", "--site", str(scene_files["site"]), "--detections", f"cam1={scene_files['cam1']}",
        "--detections", f"cam2={drifting}", "--fps", "cam2=15", "--out", str(out), stdout=stdout,
    )  # fmt: skip
    cam2 = read_offsets(out).cameras["cam2"]
    assert cam2.typed_offset_s == pytest.approx(0.39, abs=1e-4)
    assert cam2.typed_drift_s_per_h == pytest.approx(3.0, abs=0.05)
    assert cam2.drift_s_per_h == cam2.typed_drift_s_per_h  # 15 s: no drift fitted on top
    assert "(stamped +3.0" in stdout.getvalue() and "apply it" not in stdout.getvalue()
    call_command(
        "offsets", "--site", str(scene_files["site"]), "--detections", f"cam1={scene_files['cam1']}",
        "--detections", f"cam2={drifting}", "--out", str(out), stdout=StringIO(),
    )  # fmt: skip
    assert read_offsets(out).cameras["cam2"].typed_drift_s_per_h == 0.0
    with pytest.raises(CommandError, match="write CAMERA=FPS"):
        call_command("offsets", "--site", str(scene_files["site"]), "--detections", f"cam1={scene_files['cam1']}",
                     "--detections", f"cam2={drifting}", "--fps", "cam2=0", "--out", str(out))  # fmt: skip
