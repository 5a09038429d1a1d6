"""The analysis's pre-flight check: everything the analysis needs, checked before any work starts.

The study page runs it to enable the Analyse button (or to list, per camera, what is missing and
where to fix it), and ``worker.analysis.analysis_start`` runs it again and refuses with the same
messages, creating no job. What it checks is what the stages would otherwise find only after
the detection has run for minutes:

* the study has clips, all validated, and no analysis of it is running;
* each camera with clips can map its pixels to the plan — the very rule the tracking stage uses
  (``calibration.nominal.with_nominal_lens`` then ``core.fusion.mapping.mapping_from_site_camera``:
  point pairs or a homography are enough; a camera without a lens calibration is a pinhole without
  distortion);
* no two clips of one camera overlap on the study clock (their offsets), which would count every
  road user twice.

A camera of the site with no clip in the study is left out of the analysis; that is a note, not a
refusal.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from django.urls import reverse

from calibration.models import Camera
from calibration.nominal import with_nominal_lens
from calibration.services import site_export
from core.fusion.mapping import CalibrationError, mapping_from_site_camera
from jobs.models import Job
from video_ingest.models import Clip, Study

#: Two clips of one camera may share this much of the study clock (seconds): a recorder that starts
#: a new file repeats a frame or two.
OVERLAP_TOLERANCE_S = 0.5


@dataclass(frozen=True)
class CameraCheck:
    """What one camera lacks for the analysis, and where to fix it.

    ``problems`` refuse the analysis; ``notes`` do not. ``fix_url``/``fix_label``: the page to fix the
    first problem (the camera's calibration workbench, or the study's clip table).
    """

    camera_id: int
    name: str
    problems: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    fix_url: str = ""
    fix_label: str = ""


@dataclass(frozen=True)
class Preflight:
    """The outcome: study-wide ``problems`` (no clips, clips still validating, an analysis running) and one
    :class:`CameraCheck` per camera of the site."""

    problems: list[str]
    cameras: list[CameraCheck]

    @property
    def ok(self) -> bool:
        return not self.problems and not any(c.problems for c in self.cameras)

    @property
    def blocking_cameras(self) -> list[CameraCheck]:
        return [c for c in self.cameras if c.problems]

    def messages(self) -> list[str]:
        """Every refusal as one sentence (the same words the study page lists)."""
        out = list(self.problems)
        for check in self.blocking_cameras:
            out.extend(f"{check.name}: {problem}" for problem in check.problems)
        return out


def analysis_preflight(*, study: Study) -> Preflight:
    """Check the study's clips, offsets and every camera's calibration (see the module doc); writes nothing."""
    problems: list[str] = []
    if Job.objects.filter(
        study=study, kind=Job.Kind.ANALYZE_STUDY, state__in=[Job.State.QUEUED, Job.State.RUNNING]
    ).exists():
        problems.append("An analysis of this study is already running; wait for it or open its job.")
    clips = list(Clip.objects.filter(study=study).select_related("camera").order_by("start_offset_s", "pk"))
    if not clips:
        problems.append("Upload the study's clips first.")
    pending = [c.original_name for c in clips if c.status != Clip.Status.VALID]
    if pending:
        problems.append(f"Wait until every clip is validated ({', '.join(pending)} still pending).")
    exported = {c["name"]: c for c in site_export(site=study.site)["cameras"]}
    checks = []
    for camera in study.site.cameras.order_by("name"):
        own = [c for c in clips if c.camera_id == camera.pk]
        checks.append(_camera_check(study, camera, own, exported.get(camera.name, {})))
    return Preflight(problems, checks)


def _camera_check(study: Study, camera: Camera, clips: list[Clip], exported: dict[str, object]) -> CameraCheck:
    workbench = reverse("camera-workbench", args=[camera.pk])
    if not clips:
        return CameraCheck(
            camera.pk, camera.name, notes=["no clip in this study: the analysis leaves this camera out."]
        )
    problems = _calibration_problems(camera, dict(exported))
    if problems:
        return CameraCheck(camera.pk, camera.name, problems, fix_url=workbench, fix_label=f"Calibrate {camera.name}")
    overlaps = _overlaps(clips)
    if overlaps:
        return CameraCheck(
            camera.pk,
            camera.name,
            overlaps,
            fix_url=reverse("study-detail", args=[study.pk]) + "#clips-card",
            fix_label="The study's clips",
        )
    return CameraCheck(camera.pk, camera.name)


def _calibration_problems(camera: Camera, exported: dict[str, object]) -> list[str]:
    """Why the camera cannot map its pixels to the plan, in the workbench's words; [] when it can."""
    if not exported.get("image_size"):
        return []  # known once a clip is validated; until then the study-wide "wait" says it
    pairs = len(camera.point_pairs or [])
    if camera.H is None and not camera.regions:
        if pairs == 0:
            return [
                "no ground calibration: click at least 4 points in its image and the same points on the plan "
                "(8 or more spread over the area you analyse is better)."
            ]
        if pairs < 4:
            return [f"{pairs} point pair(s) so far: add {4 - pairs} more (4 at least)."]
    try:
        mapping_from_site_camera(with_nominal_lens(exported))
    except CalibrationError as problem:
        return [f"its calibration cannot map the image to the plan ({problem.problem}); fix it in the workbench."]
    return []


def _overlaps(clips: list[Clip]) -> list[str]:
    """A sentence for each pair of consecutive clips of one camera that overlap on the study clock."""
    spans = [(*span, c) for c in clips if (span := c.study_span()) is not None]  # with each clip's drift
    spans.sort(key=lambda s: s[0])
    out: list[str] = []
    if not spans:
        return out
    last_end, last = spans[0][1], spans[0][2]  # the clip reaching furthest so far
    for start, end, clip in spans[1:]:
        if last_end - start > OVERLAP_TOLERANCE_S:
            out.append(
                f"clips {last.original_name} (to {last_end:.1f} s) and {clip.original_name} (from {start:g} s) "
                f"overlap by {min(last_end, end) - start:.1f} s on the study clock: one of their offsets is wrong; "
                "delete that clip and upload it again with its offset."
            )
        if end > last_end:
            last_end, last = end, clip
    return out
