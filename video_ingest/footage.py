"""The footage checks of a study's clips (issue 20): did each camera move since its calibration, and which minutes
of each clip are usable — run, stored, summarised for the study page, and the calibration carried over.

* :func:`footage_check_clip` runs both checks of one clip (``core.perception.camera_motion`` against the camera's
  calibration frame — the frame the workbench shows, from the middle of the camera's first validated clip — and
  ``core.perception.image_quality`` over every frame, with the detector's confidences from the clip's stored
  detections when it has them) and stores a :class:`~video_ingest.footage_models.ClipCheck`;
* :func:`stale_clips` says which clips need their check (missing, failed or older than their inputs); the job that
  runs them (``Job.Kind.FOOTAGE_CHECK``, by the study page's button and by every analysis after its safety
  measures) is in ``video_ingest.footage_jobs``;
* :func:`study_footage` is what the study page shows: per clip the verdicts, the quality timeline's windows on the
  study clock, and the time the counts and conflicts cover (``video_ingest.footage_coverage``: the recording less
  the periods when no camera has a usable picture);
* :func:`calibration_carry_over` makes a new camera of the site whose calibration is the moved camera's carried
  through the estimated image homography and re-fitted (``calibration.pairs_services``), and moves the study's
  clips that share the move onto it: the old camera keeps the calibration that fits its other studies.
"""

from __future__ import annotations

import contextlib
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from django.conf import settings
from django.core.exceptions import ValidationError
from django.db import transaction
from django.utils import timezone

from calibration import limits
from calibration.models import Camera
from calibration.pairs_services import camera_pairs_update
from calibration.services import camera_create, camera_model_of
from calibration.workbench_services import camera_frame, undistort_image
from config.storage import local_path
from core.clock import clip_seconds_on_study_clock
from core.fingerprint import fingerprint_of
from core.geometry.camera import CameraModel, undistort_points
from core.geometry.homography import image_to_plan
from core.perception.camera_motion import (
    MOVE_THRESHOLD_PX,
    MotionReport,
    carry_over_points,
    check_clip_motion,
    frame_corners,
    homography_distance_px,
    sample_frames,
)
from core.perception.errors import ClipError
from core.perception.image_quality import QualitySettings, assess_quality, measure_video
from core.perception.io import read_detections
from core.perception.video import FrameSource
from jobs.models import Job
from jobs.services import job_can_retry, job_is_stalled
from video_ingest.footage_coverage import (
    ClipSpan,
    StudyCoverage,
    Window,
    coverage_of,
    study_coverage,
    unusable_windows,
)
from video_ingest.footage_models import ClipCheck
from video_ingest.models import Clip, Study

#: ``progress(fraction)``: how far one clip's check has got, 0–1.
Progress = Callable[[float], None]

#: Bump when a check's method changes: every stored result becomes stale.
CHECKS_VERSION = 1
#: The share of one clip's progress that measuring every frame takes; comparing the samples takes the rest.
MEASURE_SHARE = 0.7


def quality_settings() -> QualitySettings:
    """The quality thresholds, with the window from ``FOOTAGE_QUALITY_WINDOW_S`` (a Django setting; 60 s)."""
    return QualitySettings(window_s=float(getattr(settings, "FOOTAGE_QUALITY_WINDOW_S", 60.0)))


def reference_clip(camera: Camera) -> Clip | None:
    """The clip whose middle frame the camera was calibrated on (``calibration.workbench_services.camera_frame``'s
    rule: the camera's first validated clip)."""
    return camera.clips.filter(status=Clip.Status.VALID).order_by("created_at").first()


def check_fingerprint(clip: Clip) -> str:
    """SHA-256 of what a clip's checks depend on (module doc)."""
    camera = clip.camera
    reference = reference_clip(camera)
    detections = getattr(clip, "detections", None)
    return fingerprint_of(
        {
            "version": CHECKS_VERSION,
            "window_s": quality_settings().window_s,
            "clip": clip.sha256,
            "fps": clip.fps,
            "reference": [reference.pk, reference.sha256] if reference is not None else None,
            "calibration": [camera.lens, camera.K, camera.dist, camera.point_pairs, camera.H, camera.rois],
            "detections": detections.fingerprint if detections is not None else None,
        }
    )


def study_area_px(camera: Camera, size: tuple[int, int]) -> np.ndarray:
    """(N, 2) raw px whose movement is the shift: the corners of the camera's regions of interest, else its
    calibration's image points, else the frame's inset corners."""
    rois = [p for roi in camera.rois or [] for p in roi]
    if rois:
        return np.asarray(rois, dtype=np.float64)
    pairs = [p["image"] for p in camera.point_pairs or []]
    if len(pairs) >= 3:
        return np.asarray(pairs, dtype=np.float64)
    return frame_corners(*size)


def _lens(camera: Camera) -> CameraModel | None:
    return camera_model_of(camera)


def compares_raw(lens: CameraModel | None) -> bool:
    """A fisheye is compared on its raw frames, its features undistorted point by point (its undistorted picture
    is stretched beyond use at the edges); any other camera on its undistorted frames, where ECC refines."""
    return lens is not None and lens.kind == "fisheye"


def _motion(clip: Clip, path: Any, progress: Progress | None = None) -> tuple[MotionReport, str]:
    """The clip's frames against the camera's calibration frame (:func:`compares_raw` says which pixels);
    ``progress`` hears of each frame read (the samples, then the bisection of a move)."""
    camera = clip.camera
    reference = reference_clip(camera)
    if reference is None:
        raise ValidationError(f"{camera.name} has no validated clip to be its calibration frame.")
    lens = _lens(camera)
    raw = compares_raw(lens)
    ref = camera_frame(camera=camera, undistorted=lens is not None and not raw)
    size = (ref.shape[1], ref.shape[0])
    area = study_area_px(camera, size)
    points = area if raw else undistort_points(lens, area)
    points = points[np.all(np.isfinite(points), axis=1)]
    to_plan: Callable[[np.ndarray], np.ndarray] | None = None
    if camera.H is not None:
        H_plan = np.asarray(camera.H, dtype=np.float64)
        plan_lens = lens if raw else None  # the points are raw (through the lens) or already undistorted

        def to_plan(p: np.ndarray) -> np.ndarray:
            return image_to_plan(plan_lens, H_plan, p)

    fps, count = float(clip.fps or 0), int(clip.frame_count or 0)
    expected = max(1, len(sample_frames(count, fps)) if fps > 0 and count > 0 else 1)
    reads = [0]

    def read(index: int) -> np.ndarray | None:
        reads[0] += 1
        if progress is not None:  # the bisection of a move reads past the samples: the bar waits near its end
            progress(min(0.99, reads[0] / expected))
        try:
            with FrameSource(path, frames=[index]) as source:
                frame = next(iter(source.read()), None)
        except ClipError:
            return None
        if frame is None:
            return None
        return undistort_image(lens, frame[1]) if lens is not None and not raw else frame[1]

    report = check_clip_motion(
        ref,
        read,
        frame_count=int(clip.frame_count or 0),
        fps=float(clip.fps or 0),
        points=points,
        to_plan=to_plan,
        lens=lens if raw else None,
    )
    middle = (reference.frame_count or 1) // 2
    return report, f"{reference.original_name} (clip {reference.pk}) frame {middle}"


def _scores(clip: Clip) -> list[tuple[float, float]]:
    """(clip seconds, confidence) of every stored detection of the clip; [] before its detection ran."""
    stored = getattr(clip, "detections", None)
    if stored is None or not clip.fps:
        return []
    out: list[tuple[float, float]] = []
    with local_path(stored.file) as path:
        for record in read_detections(path):
            t = record["frame"] / clip.fps
            out.extend((t, float(obj["score"])) for obj in record["objects"])
    return out


def footage_check_clip(*, clip: Clip, progress: Progress | None = None) -> ClipCheck:
    """Run both checks of ``clip`` now and store the result (a clip that cannot be decoded: a failed check with
    the reason). ``progress(fraction)`` hears how far it has got.

    The row is written once, when the result is complete: a worker killed mid-check leaves the clip's previous
    result (or none) as it was, never half a result, and the job's retry runs the clip again."""
    fingerprint = check_fingerprint(clip)
    started, began = time.monotonic(), timezone.now()
    report = progress or (lambda fraction: None)
    try:
        with local_path(clip.file) as path:
            settings_ = quality_settings()
            stats, fps = measure_video(
                path,
                fps=clip.fps or None,
                settings=settings_,
                progress=lambda f: report(MEASURE_SHARE * f),
                frame_count=int(clip.frame_count or 0),
            )
            quality = assess_quality(stats, fps=fps, scores=_scores(clip), settings=settings_)
            motion, reference = _motion(clip, path, lambda f: report(MEASURE_SHARE + (1 - MEASURE_SHARE) * f))
    except (ClipError, ValidationError) as problem:
        message = problem.messages[0] if isinstance(problem, ValidationError) else str(problem)
        values: dict[str, Any] = {"state": ClipCheck.State.FAILED, "error": message, "motion": None, "quality": None,
                                  "moved": False, "usable_s": None, "duration_s": None, "reference": ""}  # fmt: skip
    else:
        values = {
            "state": ClipCheck.State.DONE,
            "error": "",
            "reference": reference[:300],
            "motion": _json_safe(motion.as_dict()),
            "quality": _json_safe(quality.as_dict()),
            "moved": motion.flagged,
            "usable_s": quality.usable_s,
            "duration_s": quality.duration_s,
        }
    values.update(fingerprint=fingerprint, seconds=time.monotonic() - started, started_at=began)
    check, _ = ClipCheck.objects.update_or_create(clip=clip, defaults=values)
    report(1.0)
    return check


def _json_safe(value: Any) -> Any:
    """``value`` with every non-finite float as None (JSON has no NaN)."""
    if isinstance(value, float):
        return value if np.isfinite(value) else None
    if isinstance(value, dict):
        return {k: _json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_safe(v) for v in value]
    return value


def stale_clips(study: Study) -> list[Clip]:
    """The study's validated clips whose check is missing, failed or older than their inputs."""
    clips = list(Clip.objects.filter(study=study, status=Clip.Status.VALID).select_related("camera", "detections"))
    checks = {c.clip_id: c for c in ClipCheck.objects.filter(clip__in=clips)}
    return [
        clip
        for clip in clips
        if clip.pk not in checks
        or checks[clip.pk].state != ClipCheck.State.DONE
        or checks[clip.pk].fingerprint != check_fingerprint(clip)
    ]


# ---- the study page ------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class ClipFootage:
    """One clip's row on the study page."""

    clip: Clip
    check: ClipCheck | None
    stale: bool
    motion: dict[str, Any] = field(default_factory=dict)
    quality: dict[str, Any] = field(default_factory=dict)

    @property
    def carry_over_possible(self) -> bool:
        """A camera that moved once, before or at the clip's start, with a calibration to carry."""
        return (
            self.check is not None
            and self.motion.get("verdict") == "moved"
            and bool(self.clip.camera.point_pairs)
            and not self.stale
        )

    @property
    def unusable_minutes(self) -> float:
        return sum(w["end_s"] - w["start_s"] for w in self.quality.get("windows", []) if not w["usable"]) / 60

    @property
    def usable_s(self) -> float | None:
        """Seconds of the clip whose picture is usable and whose camera is where its calibration says (the page's
        "Usable"): its length less its not-usable windows (``footage_coverage.unusable_windows``), overlaps once.
        None before a finished check."""
        if self.check is None or self.check.state != ClipCheck.State.DONE or self.check.duration_s is None:
            return None
        fps, frames = float(self.clip.fps or 0), int(self.clip.frame_count or 0)
        windows = unusable_windows(self.quality, self.motion, frame_count=frames, fps=fps)
        return coverage_of([ClipSpan("", 0.0, float(self.check.duration_s), windows)]).covered_s

    @property
    def moved_windows(self) -> list[Window]:
        """The clip's "camera moved" windows (clip seconds, with their reason); [] before a finished check."""
        fps, frames = float(self.clip.fps or 0), int(self.clip.frame_count or 0)
        return unusable_windows(None, self.motion, frame_count=frames, fps=fps)


@dataclass(frozen=True)
class StudyFootage:
    """The study's footage checks: rows per clip, the timeline's windows (study clock), the coverage, and the
    study's last footage-check job (None before the first)."""

    rows: list[ClipFootage]
    timeline: list[dict[str, Any]]
    coverage: StudyCoverage
    job: Job | None = None

    @property
    def covered_s(self) -> float:
        return self.coverage.covered_s

    @property
    def recorded_s(self) -> float:
        return self.coverage.recorded_s

    @property
    def excluded(self) -> list[str]:
        return [e.words for e in self.coverage.excluded]

    @property
    def checked(self) -> bool:
        return any(r.check is not None and r.check.state == ClipCheck.State.DONE for r in self.rows)

    @property
    def pending(self) -> bool:
        """The last check job is queued, or running with a worker that still reports."""
        return self.job is not None and not self.job.is_finished and not job_is_stalled(self.job)

    @property
    def stopped(self) -> bool:
        """The last check job failed or lost its worker: the Jobs card has its Retry."""
        return self.job is not None and job_can_retry(self.job)

    @property
    def any_stale(self) -> bool:
        return any(r.stale for r in self.rows)


def last_footage_job(study: Study) -> Job | None:
    """The study's newest footage-check job (one the page's button queued, or an analysis's stage)."""
    return Job.objects.filter(study=study, kind=Job.Kind.FOOTAGE_CHECK).order_by("-created_at", "-id").first()


def study_footage(*, study: Study) -> StudyFootage:
    """What the study page's footage section shows (module doc)."""
    clips = list(Clip.objects.filter(study=study).select_related("camera", "detections").order_by("camera__name"))
    checks = {c.clip_id: c for c in ClipCheck.objects.filter(clip__in=clips)}
    rows, timeline = [], []
    for clip in clips:
        check = checks.get(clip.pk)
        done = check if check is not None and check.state == ClipCheck.State.DONE else None
        stale = clip.status == Clip.Status.VALID and (done is None or done.fingerprint != check_fingerprint(clip))
        motion = (done.motion or {}) if done is not None else {}
        quality = (done.quality or {}) if done is not None else {}
        rows.append(ClipFootage(clip, check, stale, motion, quality))
        windows = [(w["start_s"], w["end_s"], w["usable"], w["reasons"]) for w in quality.get("windows", [])]
        # The camera's moved time, drawn red over the picture's windows (the figure draws "not usable" last).
        windows += [(a, b, False, reasons) for a, b, reasons in rows[-1].moved_windows]
        for start, end, usable, reasons in windows:
            # The clip's seconds on the study clock with its offset and drift (core.clock, the one stamping).
            on_study = clip_seconds_on_study_clock([start, end], clip.start_offset_s, clip.clock_drift_s_per_h)
            timeline.append({"camera": clip.camera.name, "clip": clip.original_name, "usable": usable,
                             "start_s": float(on_study[0]), "end_s": float(on_study[1]),
                             "reasons": reasons})  # fmt: skip
    return StudyFootage(rows, timeline, study_coverage(study=study), last_footage_job(study))


def timeline_figure(footage: StudyFootage) -> dict[str, Any]:
    """The quality timeline as a plotly figure: one row per camera, each window a bar on the study clock, green
    when usable and red when not, its reasons on hover."""
    cameras = sorted({w["camera"] for w in footage.timeline})
    data = []
    for usable, colour, name in ((True, "#2e7d32", "usable"), (False, "#c62828", "not usable")):
        windows = [w for w in footage.timeline if w["usable"] is usable]
        if not windows:
            continue
        data.append(
            {
                "type": "bar",
                "orientation": "h",
                "name": name,
                "y": [w["camera"] for w in windows],
                "x": [round(w["end_s"] - w["start_s"], 3) for w in windows],
                "base": [round(w["start_s"], 3) for w in windows],
                "marker": {"color": colour, "line": {"color": "#ffffff", "width": 1}},
                "customdata": [
                    [w["clip"], "; ".join(w["reasons"]) or "usable", round(w["start_s"]), round(w["end_s"])]
                    for w in windows
                ],
                "hovertemplate": "%{y} · %{customdata[0]}<br>%{customdata[2]}–%{customdata[3]} s: "
                "%{customdata[1]}<extra></extra>",
            }
        )
    return {
        "data": data,
        "layout": {
            "barmode": "overlay",
            "height": 80 + 40 * max(1, len(cameras)),
            "margin": {"l": 70, "r": 20, "t": 10, "b": 40},
            "xaxis": {"title": {"text": "study clock (s)"}},
            "yaxis": {"categoryorder": "category descending"},
            "legend": {"orientation": "h", "y": -0.35},
        },
    }


# ---- carrying the calibration over -----------------------------------------------------------------------------


def _moved_name(camera: Camera, study: Study) -> str:
    base = f"{camera.name} moved ({study.name})"[: limits.MAX_NAME_CHARS - 4]
    name, k = base, 2
    while Camera.objects.filter(site=camera.site, name=name).exists():
        name, k = f"{base} {k}", k + 1
    return name


def _inside(points: np.ndarray, size: tuple[int, int]) -> np.ndarray:
    return np.all(np.isfinite(points), axis=1) & (points[:, 0] >= 0) & (points[:, 1] >= 0) & (
        points[:, 0] <= size[0]) & (points[:, 1] <= size[1])  # fmt: skip


@transaction.atomic
def calibration_carry_over(*, clip: Clip) -> Camera:
    """A new camera of the site calibrated for the moved view of ``clip``'s camera (module doc): its pairs' image
    points carried through the clip's image homography (and its lens), re-fitted; its regions of interest and
    homography regions carried too; the study's clips of the camera that moved the same way moved onto it."""
    check = ClipCheck.objects.filter(clip=clip).first()
    row = ClipFootage(clip, check, check is None or check.fingerprint != check_fingerprint(clip),
                      (check.motion or {}) if check else {})  # fmt: skip
    if not row.carry_over_possible:
        raise ValidationError(
            "Only a clip whose whole length shows the camera moved, checked since its last change, can carry the "
            "calibration over; a camera that moved mid-clip needs the clip split at the move (or calibrate again)."
        )
    camera = clip.camera
    size = (int(camera.image_width or clip.width or 0), int(camera.image_height or clip.height or 0))
    H = np.asarray(row.motion["segments"][0]["H"], dtype=np.float64)
    lens = _lens(camera)
    new = camera_create(site=camera.site, name=_moved_name(camera, clip.study), lens=camera.lens)
    new.image_width, new.image_height = size
    new.K, new.dist = camera.K, list(camera.dist or [])
    new.intrinsics_source, new.intrinsics_rms_px = camera.intrinsics_source, camera.intrinsics_rms_px
    new.description = f"{camera.name} after it moved (from {clip.original_name}); calibration carried over"[:300]
    rois = []
    for roi in camera.rois or []:
        moved = np.clip(carry_over_points(H, np.asarray(roi, dtype=np.float64), lens), 0, size)
        rois.append(moved.tolist())
    new.rois = rois
    new.save()
    image = np.asarray([p["image"] for p in camera.point_pairs], dtype=np.float64)
    carried = carry_over_points(H, image, lens)
    keep = _inside(carried, size)
    pairs = [{"image": carried[k].tolist(), "plan": list(camera.point_pairs[k]["plan"])} for k in np.flatnonzero(keep)]
    regions = [
        {"name": r["name"], "polygon": np.clip(carry_over_points(H, np.asarray(r["polygon"]), lens), 0, size).tolist()}
        for r in camera.regions or []
    ]
    camera_pairs_update(camera=new, pairs=pairs, regions=regions)
    same = [clip.pk]
    for other in ClipCheck.objects.filter(clip__study=clip.study, clip__camera=camera, moved=True).exclude(clip=clip):
        segments = (other.motion or {}).get("segments", [])
        with contextlib.suppress(KeyError, ValueError):
            if (other.motion or {}).get("verdict") == "moved" and homography_distance_px(
                np.asarray(segments[0]["H"]), H, frame_corners(*size)
            ) <= MOVE_THRESHOLD_PX:
                same.append(other.clip_id)
    Clip.objects.filter(pk__in=same).update(camera=new)
    return new


def carry_over_error_m(camera: Camera, new: Camera, H: np.ndarray) -> float | None:
    """Largest plan distance (m) between the new calibration and the old one carried exactly, at the old pairs'
    image points: ``new(H·p)`` against ``old(p)`` (lens models applied). None without calibrations."""
    if camera.H is None or new.H is None or not camera.point_pairs:
        return None
    lens = _lens(camera)
    image = np.asarray([p["image"] for p in camera.point_pairs], dtype=np.float64)
    old = image_to_plan(lens, camera.H, image)
    new_plan = image_to_plan(_lens(new), new.H, carry_over_points(H, image, lens))
    errors = np.linalg.norm(new_plan - old, axis=1)
    errors = errors[np.isfinite(errors)]
    return float(errors.max()) if errors.size else None
