"""The time a study's counts, conflicts and rates cover once the footage checks have spoken (issue 20 item 3).

**The rule.** Every camera of a study is calibrated onto the study area, so each one sees (its part of) it. A
moment of the study clock is

* *recorded* while at least one clip runs (its ``start_offset_s`` to the end ``core.clock.clip_span`` stamps with
  its clock drift: ``start_offset_s + frame_count / fps * (1 + clock_drift_s_per_h / 3600)``; its windows' clip
  seconds go onto the study clock the same way, ``core.clock.clip_seconds_on_study_clock``);
* *covered* while at least one of the clips recording then is usable then: its check is done and the moment is in
  none of its windows that the check calls not usable — or the clip has no finished check yet (nothing is known
  against it, so it counts as before the checks). A clip's not-usable windows are its picture-quality windows
  ("dark", "glare"...) and the time its camera spends away from its calibration ("camera moved":
  ``core.perception.camera_motion.moved_windows`` — the whole clip for "moved", from each move's frame for "moved
  mid-clip"), whose road users the stale calibration puts metres off on the plan;
* *excluded* when it is recorded but not covered: every camera recording then has a picture that is not usable
  or has moved. Its reasons are those of the windows that cover it ("dark", "camera moved"...), with the camera of
  each.

One dark camera of two therefore takes no time out: the other still sees the road users (fusion carries them). The
rates use the covered time (``conflicts.rates``, ``core.measures.exposure.less_excluded``), and the conflicts found
inside an excluded period move to "needs a look" (``conflicts.footage_marks``).

:func:`coverage_of` is the rule on plain numbers (seconds on the study clock); :func:`study_coverage` reads a
study's clips and their checks.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

from core.clock import clip_seconds_on_study_clock, clip_span
from core.perception.camera_motion import MOVED_REASON, moved_windows
from video_ingest.footage_models import ClipCheck
from video_ingest.models import Clip, Study


@dataclass(frozen=True)
class ClipSpan:
    """One clip on the study clock: ``[start_s, end_s)`` recorded by ``camera``; ``unusable``: its not-usable
    windows ``(start_s, end_s, reasons)`` on the study clock, each reason short ("dark", "glare")."""

    camera: str
    start_s: float
    end_s: float
    unusable: Sequence[tuple[float, float, Sequence[str]]] = ()


@dataclass(frozen=True)
class Excluded:
    """One excluded period ``[start_s, end_s)`` of the study clock; ``reasons``: (camera, short reason) pairs."""

    start_s: float
    end_s: float
    reasons: tuple[tuple[str, str], ...]

    @property
    def why(self) -> str:
        """The reasons without their cameras, in order: "dark, glare"."""
        return ", ".join(dict.fromkeys(reason for _, reason in self.reasons))

    @property
    def words(self) -> str:
        """ "15–30 s: cam1 dark; cam2 dark, glare"."""
        cameras: dict[str, list[str]] = {}
        for camera, reason in self.reasons:
            cameras.setdefault(camera, []).append(reason)
        detail = "; ".join(f"{camera} {', '.join(reasons)}" for camera, reasons in cameras.items())
        return f"{self.start_s:.0f}–{self.end_s:.0f} s: {detail}"


@dataclass(frozen=True)
class StudyCoverage:
    """A study's recorded and covered seconds and its excluded periods (module doc)."""

    recorded_s: float
    covered_s: float
    excluded: list[Excluded] = field(default_factory=list)

    @property
    def spans(self) -> list[tuple[float, float]]:
        """The excluded periods as ``(start_s, end_s)`` (study clock, s), in order."""
        return [(e.start_s, e.end_s) for e in self.excluded]

    def reasons_minutes(self) -> list[tuple[str, float]]:
        """(short reason, minutes excluded with it) for each reason, in order of first appearance."""
        out: dict[str, float] = {}
        for e in self.excluded:
            for reason in dict.fromkeys(r for _, r in e.reasons):
                out[reason] = out.get(reason, 0.0) + (e.end_s - e.start_s) / 60
        return list(out.items())

    def sentence(self) -> str:
        """ "cover 15.0 min of 30.0 min (excluded: dark 15.0 min)"; under two minutes in seconds ("cover 24 s of
        24 s"); no parenthesis when nothing is excluded."""
        head = f"cover {_duration(self.covered_s)} of {_duration(self.recorded_s)}"
        if not self.excluded:
            return head
        parts = ", ".join(f"{reason} {_duration(60 * minutes)}" for reason, minutes in self.reasons_minutes())
        return f"{head} (excluded: {parts})"

    def reason_at(self, t_s: float) -> str | None:
        """The short reasons of the excluded period holding ``t_s`` (study clock, s), None when it is covered."""
        for e in self.excluded:
            if e.start_s <= t_s < e.end_s:
                return e.why
        return None


def coverage_of(clips: Sequence[ClipSpan]) -> StudyCoverage:
    """The rule of the module doc on ``clips``: recorded and covered seconds and the excluded periods (adjacent
    pieces with the same reasons joined). No clips: nothing recorded."""
    edges = sorted({t for c in clips for t in (c.start_s, c.end_s)} |
                   {t for c in clips for a, b, _ in c.unusable for t in (a, b)})  # fmt: skip
    recorded = covered = 0.0
    excluded: list[Excluded] = []
    for a, b in itertools.pairwise(edges):
        if b <= a:
            continue
        mid = (a + b) / 2
        running = [c for c in clips if c.start_s <= mid < c.end_s]
        if not running:
            continue
        recorded += b - a
        reasons: list[tuple[str, str]] = []
        usable = False
        for clip in running:
            bad = [w for w in clip.unusable if w[0] <= mid < w[1]]
            if not bad:
                usable = True
                break
            reasons.extend((clip.camera, str(r)) for w in bad for r in w[2])
        if usable:
            covered += b - a
            continue
        why = tuple(dict.fromkeys(reasons))
        if excluded and abs(excluded[-1].end_s - a) < 1e-9 and excluded[-1].reasons == why:
            excluded[-1] = Excluded(excluded[-1].start_s, b, why)
        else:
            excluded.append(Excluded(a, b, why))
    return StudyCoverage(recorded, covered, excluded)


def short_reason(reason: str) -> str:
    """ "dark (mean luminance 19 of 255)" → "dark": a window's reason without its measurement."""
    return reason.split(" (", 1)[0].strip()


#: A not-usable window: (start_s, end_s, reasons), seconds on the clip's (or the study's) clock.
Window = tuple[float, float, list[str]]


def unusable_windows(
    quality: dict[str, Any] | None, motion: dict[str, Any] | None, *, frame_count: int, fps: float
) -> list[Window]:
    """A finished check's not-usable windows ``(start_s, end_s, reasons)`` in clip seconds, full reasons ("dark
    (mean luminance 12 of 255)", "camera moved (up to 4.2 px, 0.35 m on the plan)"): its quality windows that are not
    usable, then the time its camera is away from its calibration (module doc). ``quality``/``motion``: the stored
    ``ClipCheck.quality``/``motion`` (None: nothing known)."""
    out: list[Window] = [
        (float(w["start_s"]), float(w["end_s"]), [str(r) for r in w["reasons"]])
        for w in (quality or {}).get("windows", [])
        if not w.get("usable", True)
    ]
    segments = [(int(g["first"]), bool(g["moved"])) for g in (motion or {}).get("segments", [])]
    moved = moved_windows(segments, frame_count=frame_count, fps=fps)
    out += [(a, b, [_moved_words(motion or {})]) for a, b in moved]
    return out


def _moved_words(motion: dict[str, Any]) -> str:
    """ "camera moved (up to 4.2 px, 0.35 m on the plan)": the reason with the check's largest shift."""
    shift_px, shift_m = motion.get("shift_px"), motion.get("shift_m")
    parts = [f"up to {shift_px:.1f} px"] if shift_px is not None else []
    parts += [f"{shift_m:.2f} m on the plan"] if shift_m is not None else []
    return f"{MOVED_REASON} ({', '.join(parts)})" if parts else MOVED_REASON


def clip_spans_of(study_ids: Sequence[int]) -> dict[int, list[ClipSpan]]:
    """Per study of ``study_ids``: its clips with a known length on the study clock, with the not-usable windows of
    their finished checks (:func:`unusable_windows`). A stale result counts: a changed calibration or detections
    change no picture, and a camera that moved stays out until its clip is checked again — after the calibration is
    carried over, against the new camera's calibration, when it counts again. One query, however many studies (the
    site's tables read every study's)."""
    rows = (
        Clip.objects.filter(study_id__in=list(study_ids))
        .order_by("study_id", "pk")
        .values_list(
            "study_id",
            "camera__name",
            "start_offset_s",
            "clock_drift_s_per_h",
            "fps",
            "frame_count",
            "footage_check__state",
            "footage_check__quality",
            "footage_check__motion",
        )
    )
    out: dict[int, list[ClipSpan]] = {int(pk): [] for pk in study_ids}
    for study_id, camera, offset, drift, fps, frame_count, state, quality, motion in rows:
        if not fps or not frame_count:
            continue
        start, end = clip_span(int(frame_count), float(offset), float(fps), float(drift))
        windows = (
            unusable_windows(quality, motion, frame_count=frame_count, fps=fps) if state == ClipCheck.State.DONE else []
        )
        unusable = []
        for a, b, reasons in windows:
            a_s, b_s = clip_seconds_on_study_clock([a, b], float(offset), float(drift))
            unusable.append((float(a_s), float(b_s), [short_reason(r) for r in reasons]))
        out[study_id].append(ClipSpan(camera, start, end, unusable))
    return out


def study_coverage(*, study: Study) -> StudyCoverage:
    """The study's coverage by the rule of the module doc."""
    return coverage_of(clip_spans_of([study.pk])[study.pk])


def study_coverages(study_ids: Sequence[int]) -> dict[int, StudyCoverage]:
    """:func:`study_coverage` of each study of ``study_ids``, in one query."""
    return {pk: coverage_of(spans) for pk, spans in clip_spans_of(study_ids).items()}


def study_checked(*, study: Study) -> bool:
    """Whether any clip of the study has a finished footage check (the pages say nothing of coverage before)."""
    return ClipCheck.objects.filter(clip__study=study, state=ClipCheck.State.DONE).exists()


def _duration(seconds: float) -> str:
    """A length of time as a page says it: whole seconds under two minutes, else minutes to one decimal."""
    return f"{seconds:.0f} s" if seconds < 120 else f"{seconds / 60:.1f} min"
