"""Each stage's fingerprint, pinned: a stored fingerprint decides whether a stage re-runs, so the bytes hashed
for a given input must never change by accident (a changed value re-runs the stage on every existing study).

The values were computed with the code before the four copies of ``sha256(json.dumps(...))`` became
``core.fingerprint.fingerprint_of``. Change a pin only together with a deliberate change of what a stage depends on.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
from types import SimpleNamespace
from typing import Any, cast

import pytest

from calibration.models import Camera
from conflicts.evidence import evidence_fingerprint
from conflicts.models import Conflict, StudyResults
from core.fingerprint import fingerprint_of
from core.perception import PipelineConfig
from video_ingest.models import Clip, DetectionsFile, Study
from worker.stages import detect, measures, track

#: Each stage's fingerprint of the inputs below.
PINNED = {
    # Changed in issue 20: the clip's start offset is no longer in it (tracking re-stamps the times), held at 0
    # (this clip's offset is 2.5: its value is what the former code gave the same clip at offset 0).
    "detection": "f67303d0579f3803615a72b7bcbd963c678df8faddbbf4b10da57781269627e2",
    "tracking": "67ed547f7fa7b748959db67d087ae5fdfd5c6e4b558ddadde5e126af4de69e45",
    "conflicts": "d80d6cd063c4f441afa416ff5aca1b863abfc914091dd9f3df5e35ad87b17141",
    # Changed in issue 17: the evidence is rendered at the page's 480 px (EVIDENCE_WIDTH, now in the fingerprint).
    "evidence": "97bd1cb6f4bfea1dc8207ae75f9934db58681aafba415f46e6680fa2974b67b7",
}


class _FixedRepr:
    """A settings object whose ``repr`` is fixed, so the pins do not move with the settings classes' fields."""

    def __init__(self, text: str) -> None:
        self.text = text

    def __repr__(self) -> str:
        return self.text


def test_the_detection_fingerprint_is_unchanged(monkeypatch: pytest.MonkeyPatch) -> None:
    manifest = {"nanodet-int8": SimpleNamespace(sha256="a" * 64), "movenet-lightning": SimpleNamespace(sha256="b" * 64)}
    monkeypatch.setattr(detect, "read_manifest", lambda _folder: manifest)
    camera = Camera(name="North", rois=[{"name": "crossing", "polygon": [[0, 0], [640, 0], [640, 480]]}])
    clip = Clip(sha256="c" * 64, fps=15.0, start_offset_s=2.5, study=Study(detection_stride=2), camera=camera)
    config = PipelineConfig(
        detector="nanodet-int8",
        pose="movenet-lightning",
        vehicle_keypoints=None,
        min_scores={"person": 0.3, "car": 0.35},
        keypoint_min_score=0.3,
        nms_iou=0.5,
        min_person_keypoints=5,
        detector_pixels=None,
        tiles=(2, 1),
        tile_overlap=0.1,
        tile_whole=False,
    )
    assert detect.detection_fingerprint(clip, config) == PINNED["detection"]
    # A corrected start offset re-runs tracking onward, never the models (issue 20).
    moved = Clip(sha256="c" * 64, fps=15.0, start_offset_s=-0.4, study=Study(detection_stride=2), camera=camera)
    assert detect.detection_fingerprint(moved, config) == PINNED["detection"]
    # Motion gating changes which frames a tile is detected on: on, it is part of the fingerprint (off: the pin).
    gated = dataclasses.replace(config, motion_gate=True)
    assert detect.detection_fingerprint(clip, gated) != PINNED["detection"]
    assert detect.detection_fingerprint(clip, dataclasses.replace(gated, motion_refresh_s=2.0)) != (
        detect.detection_fingerprint(clip, gated)
    )


def test_the_tracking_fingerprint_is_unchanged(settings: Any) -> None:
    settings.TRACKING_CHUNK_SECONDS, settings.TRACKING_OVERLAP_SECONDS = 300.0, 10.0
    detections = [DetectionsFile(fingerprint="det-2"), DetectionsFile(fingerprint="det-1")]
    cameras: list[dict[str, Any]] = [
        {
            "name": "North",
            "image_size": [640, 480],
            "K": [[500.0, 0.0, 320.0], [0.0, 500.0, 240.0], [0.0, 0.0, 1.0]],
            "dist": [0.01, 0.0, 0.0, 0.0],
            "H": [[0.1, 0.0, 1.0], [0.0, 0.1, 2.0], [0.0, 0.0, 1.0]],
            "roi": None,
            "regions": [],
            "not in the fingerprint": 1,
        },
        {"name": "South", "image_size": [1280, 720], "K": None, "H": None},
    ]
    config = cast(track.PipelineConfig, _FixedRepr("PipelineConfig(rate_hz=15.0)"))
    assert track.tracking_fingerprint(detections, cameras, config) == PINNED["tracking"]


def test_the_conflicts_fingerprint_is_unchanged() -> None:
    results = StudyResults(tracking_fingerprint="tracking-fp")
    zones = [{"name": "crosswalk", "kind": "crosswalk", "polygon": [[0.0, 0.0], [5.0, 0.0], [5.0, 3.0]]}]
    conflict_settings = cast(measures.ConflictSettings, _FixedRepr("ConflictSettings(ttc_conflict_s=1.5)"))
    assert measures._fingerprint(results, conflict_settings, zones, []) == PINNED["conflicts"]


def test_the_evidence_fingerprint_is_unchanged() -> None:
    conflict = Conflict(conflict_id="3-7-120", t_min_ttc=12.34567, first_id="3", second_id="7")
    clip = Clip(pk=42, sha256="d" * 64)
    assert evidence_fingerprint(conflict, clip, "det-fp", "tracking-fp", 15.0) == PINNED["evidence"]


@pytest.mark.parametrize(
    ("payload", "old"),
    [  # the detection stage's call had no default=str; the evidence's had no sort_keys
        ({"b": [1, 2.5, None], "a": {"y": "x", "x": True}}, {"sort_keys": True}),
        ([1, "3-7-120", 12.346, "3", "7", 42, "d" * 64, 3.0, 15.0], {"default": str}),
    ],
)
def test_one_helper_gives_the_bytes_of_each_former_copy(payload: object, old: dict[str, Any]) -> None:
    assert fingerprint_of(payload) == hashlib.sha256(json.dumps(payload, **old).encode()).hexdigest()
