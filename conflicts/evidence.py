"""Which video evidence a conflict should have: its cameras, the clip covering it, and the fingerprint
that up-to-date evidence from each clip carries.

The conflict page reads these to say whether the stored evidence is current; the evidence stage
(``worker.stages.evidence``) uses the same functions to decide what to render.
"""

from __future__ import annotations

from collections.abc import Mapping

from conflicts.models import Conflict, StudyResults
from core.fingerprint import fingerprint_of
from video_ingest.models import Clip, DetectionsFile

#: Seconds shown before and after a conflict's minimum TTC: its video evidence, and the TTC curve and speeds on
#: its page (``worker.stages.measures.conflict_curves``).
AROUND_MIN_TTC_S = 3.0
MAX_FPS = 15.0
#: Width (pixels) the evidence is rendered at: the size the conflict page shows each camera's video at
#: (``<video width="480">``, three side by side at 1440 px). Rendering at 960 px cost 2.8 × the encoding
#: (the encoder is most of the stage) for pixels the page scales away (issue 17).
EVIDENCE_WIDTH = 480
#: Bump when the drawing changes, so stored evidence is re-rendered.
RENDER_VERSION = 1


def cameras_of(conflict: Conflict) -> list[str]:
    """Cameras that saw the conflict (its ``cameras`` field), or all the site's when unknown."""
    names = [n.strip() for n in conflict.cameras.replace(";", ",").split(",") if n.strip()]
    return names or list(conflict.study.site.cameras.values_list("name", flat=True))


def clip_covering(clips: list[Clip], camera: str, t: float) -> Clip | None:
    """The camera's clip that contains study time ``t`` (the nearest one overlapping ±AROUND_MIN_TTC_S)."""
    best, best_gap = None, float("inf")
    for clip in clips:
        span = clip.study_span()  # with the clip's drift
        if clip.camera.name != camera or span is None:
            continue
        start, end = span
        gap = 0.0 if start <= t <= end else min(abs(t - start), abs(t - end))
        if gap <= AROUND_MIN_TTC_S and gap < best_gap:
            best, best_gap = clip, gap
    return best


def evidence_fingerprint(conflict: Conflict, clip: Clip, detections: str, tracking: str, fps: float) -> str:
    payload = [
        RENDER_VERSION,
        conflict.conflict_id,
        round(conflict.t_min_ttc, 3),
        conflict.first_id,
        conflict.second_id,
        clip.pk,
        clip.sha256,
        detections,
        tracking,
        AROUND_MIN_TTC_S,
        fps,
        EVIDENCE_WIDTH,
    ]
    return fingerprint_of(payload)


def evidence_fps(clips: list[Clip]) -> float:
    """One output rate for all cameras of a conflict (so they play in step): the fastest clip's, capped."""
    return min(MAX_FPS, max((c.fps or 0.0 for c in clips), default=MAX_FPS))


def current_fingerprints(
    conflict: Conflict, clips: list[Clip], *, tracking: str | None = None, detections: Mapping[int, str] | None = None
) -> dict[int, str]:
    """The fingerprint that up-to-date evidence of ``conflict`` from each clip has, by clip pk.

    ``tracking`` (the study's tracking fingerprint) and ``detections`` (clip pk -> detections
    fingerprint) are read from the database unless the caller has them already.
    """
    if tracking is None:
        results = StudyResults.objects.filter(study_id=conflict.study_id).first()
        tracking = results.tracking_fingerprint if results else ""
    if detections is None:
        detections = dict(DetectionsFile.objects.filter(clip__in=clips).values_list("clip_id", "fingerprint"))
    fps = evidence_fps(clips)
    return {c.pk: evidence_fingerprint(conflict, c, detections.get(c.pk, ""), tracking, fps) for c in clips}
