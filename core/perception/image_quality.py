"""Is the footage usable, minute by minute? Darkness, glare, blur, frozen and dropped frames, detector confidence.

Per decoded frame, :class:`FrameMeter` measures (on a copy :data:`MEASURE_WIDTH` px wide):

* mean luminance (0–255, BT.601 grey) — night, a dead iris, a lens cap;
* the share of saturated pixels (grey ≥ :attr:`QualitySettings.glare_level`) — low sun, headlights into the lens;
* sharpness, the variance of the Laplacian — blur, rain or condensation on the lens, a lost focus. It depends on
  the scene, so a window is judged against the clip's own baseline (:func:`assess_quality`);
* the largest absolute grey difference from the previous frame on a :data:`THUMB_WIDTH` px thumbnail — a run
  of frames identical to within :attr:`QualitySettings.identical_diff` for :attr:`QualitySettings.frozen_s` or
  longer is a frozen picture (an NVR repeating its last frame): in a live picture something, somewhere, moves
  by more (a road user, a leaf, the sensor's noise);
* the decoded timestamp (clip seconds): a step of about ``k / fps`` with ``k ≥ 2`` means ``k − 1`` dropped
  frames, a step of about 0 a duplicated one.

:func:`assess_quality` cuts the clip into windows of :attr:`QualitySettings.window_s` (a minute by default) on the
nominal clock (frame / fps), adds the detector's confidence distribution from the stored detections when
given, and calls each window usable or not, with every reason.

Pure: numpy and OpenCV only.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any

import cv2
import numpy as np
from numpy.typing import NDArray

#: Frames are measured at this width (px): enough for blur, a fraction of the cost of full size.
MEASURE_WIDTH = 480
#: Frames are compared with the previous one at this width (px).
THUMB_WIDTH = 160


@dataclass(frozen=True)
class QualitySettings:
    """Thresholds of the verdict (grey levels are 0–255; shares 0–1)."""

    window_s: float = 60.0
    dark_luma: float = 40.0  # median mean-luminance of a window below this: dark
    glare_level: int = 250  # a grey level at or above this is saturated
    glare_share: float = 0.05  # median share of saturated pixels above this: glare
    blur_ratio: float = 0.4  # median sharpness below this share of the clip's baseline: blurred
    frozen_s: float = 1.0  # identical frames for this long or longer are frozen
    identical_diff: float = 2.0  # largest absolute thumbnail difference at or below this: identical frames
    frozen_share: float = 0.2  # frozen frames over this share of a window: frozen
    timing_share: float = 0.05  # dropped + duplicated frames over this share of a window's frames: bad timing
    score_ratio: float = 0.75  # median detector confidence below this share of the clip's: low confidence
    min_detections: int = 20  # fewer detections in a window than this: its confidence says nothing


@dataclass(frozen=True)
class FrameStats:
    """One frame's measures: ``frame`` index, ``t_s`` decoded timestamp (clip seconds; None when the decoder
    gives none), ``luma`` mean grey level, ``saturated`` share of saturated pixels, ``sharpness`` variance of the
    Laplacian, ``diff`` largest absolute grey difference from the previous measured frame's thumbnail (None for
    the first)."""

    frame: int
    t_s: float | None
    luma: float
    saturated: float
    sharpness: float
    diff: float | None


class FrameMeter:
    """Measures frames in order (it keeps the previous frame's thumbnail for ``diff``)."""

    def __init__(self, settings: QualitySettings | None = None) -> None:
        self.settings = settings or QualitySettings()
        self._previous: NDArray[np.float32] | None = None

    def measure(self, frame: NDArray[np.uint8], index: int, t_s: float | None = None) -> FrameStats:
        """``frame``: (H, W, 3) BGR or (H, W) grey uint8."""
        gray = np.asarray(cv2.cvtColor(frame, cv2.COLOR_BGR2GRAY) if frame.ndim == 3 else frame, dtype=np.uint8)
        height, width = gray.shape[:2]
        if width > MEASURE_WIDTH:
            size = (MEASURE_WIDTH, max(1, round(height * MEASURE_WIDTH / width)))
            gray = np.asarray(cv2.resize(gray, size, interpolation=cv2.INTER_AREA), dtype=np.uint8)
        thumb_h = max(1, round(gray.shape[0] * THUMB_WIDTH / gray.shape[1]))
        thumb = cv2.resize(gray, (THUMB_WIDTH, thumb_h), interpolation=cv2.INTER_AREA).astype(np.float32)
        diff = None if self._previous is None else float(np.max(np.abs(thumb - self._previous)))
        self._previous = thumb
        return FrameStats(
            index,
            t_s,
            float(gray.mean()),
            float(np.count_nonzero(gray >= self.settings.glare_level)) / gray.size,
            float(cv2.Laplacian(gray, cv2.CV_64F).var()),
            diff,
        )


@dataclass(frozen=True)
class QualityWindow:
    """One window ``[start_s, end_s)`` of the clip (nominal clock) and its verdict.

    ``frames``: frames measured in it; ``luma``/``saturated``/``sharpness``: medians over them; ``sharpness_ratio``:
    ``sharpness`` over the clip's baseline; ``frozen``: frames in frozen runs; ``dropped``/``duplicated``: from the
    timestamps; ``detections``, ``score_median``, ``score_p10``: the detector's confidences in the window.
    """

    start_s: float
    end_s: float
    frames: int
    usable: bool
    reasons: list[str]
    luma: float
    saturated: float
    sharpness: float
    sharpness_ratio: float | None
    frozen: int
    dropped: int
    duplicated: int
    detections: int = 0
    score_median: float | None = None
    score_p10: float | None = None

    def as_dict(self) -> dict[str, Any]:
        return dict(self.__dict__)


@dataclass(frozen=True)
class QualityReport:
    """A clip's windows; ``usable_s`` the length of its usable windows, ``duration_s`` of all; ``reason`` says why
    there are none."""

    windows: list[QualityWindow]
    fps: float
    duration_s: float
    usable_s: float
    baseline_sharpness: float | None
    score_median: float | None
    reason: str = ""
    settings: QualitySettings = field(default_factory=QualitySettings)

    def as_dict(self) -> dict[str, Any]:
        return {
            "windows": [w.as_dict() for w in self.windows],
            "fps": self.fps,
            "duration_s": self.duration_s,
            "usable_s": self.usable_s,
            "baseline_sharpness": self.baseline_sharpness,
            "score_median": self.score_median,
            "reason": self.reason,
            "window_s": self.settings.window_s,
        }


def _frozen_flags(stats: Sequence[FrameStats], fps: float, settings: QualitySettings) -> NDArray[np.bool_]:
    """Per frame: part of a run of identical frames lasting ``frozen_s`` or more (the run's first frame too: it is
    the picture that froze)."""
    n = len(stats)
    flags = np.zeros(n, dtype=bool)
    same = np.asarray([s.diff is not None and s.diff <= settings.identical_diff for s in stats])
    need = max(1, round(settings.frozen_s * fps))  # repeats of one picture
    k = 0
    while k < n:
        if not same[k]:
            k += 1
            continue
        end = k
        while end < n and same[end]:
            end += 1
        if end - k >= need:
            flags[max(0, k - 1) : end] = True
        k = end
    return flags


def _timing(stats: Sequence[FrameStats], fps: float) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """Per frame: frames dropped just before it, and whether it duplicates the previous timestamp."""
    n = len(stats)
    dropped, duplicated = np.zeros(n, dtype=np.int64), np.zeros(n, dtype=np.int64)
    times = [s.t_s for s in stats]
    if fps <= 0 or any(t is None for t in times) or n < 2 or all(t == times[0] for t in times):
        return dropped, duplicated  # no usable timestamps (an image sequence): nothing to say
    for k in range(1, n):
        step = (float(times[k]) - float(times[k - 1])) * fps  # type: ignore[arg-type]
        frames = stats[k].frame - stats[k - 1].frame  # the frames between them that were not measured
        if step < 0.5:
            duplicated[k] = 1
        elif round(step) > frames:
            dropped[k] = round(step) - frames
    return dropped, duplicated


def assess_quality(
    stats: Sequence[FrameStats],
    *,
    fps: float,
    scores: Iterable[tuple[float, float]] = (),
    settings: QualitySettings | None = None,
) -> QualityReport:
    """Windows of the clip with their verdicts (module doc).

    Args:
        stats: the frames' measures in frame order (:class:`FrameMeter`); may be empty.
        fps: the clip's nominal frame rate (frames/s).
        scores: (clip seconds, confidence 0–1) of every stored detection of the clip; may be empty.
        settings: thresholds; None: the defaults.
    """
    settings = settings or QualitySettings()
    if not stats or fps <= 0:
        reason = "no frames were decoded" if not stats else "the clip has no frame rate"
        return QualityReport([], fps, 0.0, 0.0, None, None, reason, settings)
    frames = np.asarray([s.frame for s in stats], dtype=np.int64)
    nominal = frames / fps
    window = np.floor(nominal / settings.window_s).astype(np.int64)
    frozen = _frozen_flags(stats, fps, settings)
    dropped, duplicated = _timing(stats, fps)
    luma = np.asarray([s.luma for s in stats])
    saturated = np.asarray([s.saturated for s in stats])
    sharp = np.asarray([s.sharpness for s in stats])
    score_pairs = np.asarray(list(scores), dtype=np.float64).reshape(-1, 2)
    score_window = np.floor(score_pairs[:, 0] / settings.window_s).astype(np.int64)
    score_median = float(np.median(score_pairs[:, 1])) if len(score_pairs) else None
    ids = sorted(set(window.tolist()))
    medians = {w: float(np.median(sharp[window == w])) for w in ids}
    # The clip's baseline: a sharp window of its own (the 90th percentile of the windows' medians), so a clip
    # blurred for most of its length still has its sharp minutes to compare with.
    baseline = float(np.percentile(list(medians.values()), 90))
    duration = (int(frames[-1]) + 1) / fps
    out = []
    for w in ids:
        rows = window == w
        start, end = w * settings.window_s, min((w + 1) * settings.window_s, duration)
        count = int(rows.sum())
        wl, ws, wsh = float(np.median(luma[rows])), float(np.median(saturated[rows])), medians[w]
        ratio = wsh / baseline if baseline > 0 else None
        n_frozen, n_dropped, n_dup = int(frozen[rows].sum()), int(dropped[rows].sum()), int(duplicated[rows].sum())
        in_window = score_pairs[score_window == w, 1]
        reasons = []
        if wl < settings.dark_luma:
            reasons.append(f"dark (mean luminance {wl:.0f} of 255)")
        if ws > settings.glare_share:
            reasons.append(f"glare ({ws:.0%} of the picture saturated)")
        if ratio is not None and ratio < settings.blur_ratio:
            reasons.append(f"blurred (sharpness {ratio:.0%} of the clip's sharpest minutes)")
        if n_frozen > settings.frozen_share * count:
            reasons.append(f"frozen picture ({n_frozen} of {count} frames repeat the one before)")
        expected = count + n_dropped
        if expected and (n_dropped + n_dup) > settings.timing_share * expected:
            reasons.append(f"frames missing or repeated ({n_dropped} dropped, {n_dup} duplicated)")
        w_median = float(np.median(in_window)) if len(in_window) else None
        if (
            w_median is not None
            and score_median is not None
            and len(in_window) >= settings.min_detections
            and w_median < settings.score_ratio * score_median
        ):
            reasons.append(f"low detector confidence (median {w_median:.2f}, the clip's {score_median:.2f})")
        out.append(
            QualityWindow(
                start_s=float(start),
                end_s=float(end),
                frames=count,
                usable=not reasons,
                reasons=reasons,
                luma=wl,
                saturated=ws,
                sharpness=wsh,
                sharpness_ratio=ratio,
                frozen=n_frozen,
                dropped=n_dropped,
                duplicated=n_dup,
                detections=len(in_window),
                score_median=w_median,
                score_p10=float(np.percentile(in_window, 10)) if len(in_window) else None,
            )
        )
    usable = float(sum(w.end_s - w.start_s for w in out if w.usable))
    return QualityReport(out, fps, float(duration), usable, baseline, score_median, "", settings)


def unusable_spans(windows: Iterable[dict[str, Any]], offset_s: float = 0.0) -> list[tuple[float, float, str]]:
    """(start, end, reasons) on a clock ``offset_s`` ahead of the clip's, for each run of unusable windows (as
    :meth:`QualityWindow.as_dict` writes them), neighbours with the same reasons joined."""
    spans: list[tuple[float, float, str]] = []
    for w in windows:
        if w.get("usable", True):
            continue
        start, end, why = float(w["start_s"]) + offset_s, float(w["end_s"]) + offset_s, "; ".join(w["reasons"])
        if spans and abs(spans[-1][1] - start) < 1e-6 and spans[-1][2] == why:
            spans[-1] = (spans[-1][0], end, why)
        else:
            spans.append((start, end, why))
    return spans


def covered_seconds(spans: Iterable[tuple[float, float]], holes: Iterable[tuple[float, float]]) -> tuple[float, float]:
    """(covered, total) seconds: the union of ``spans`` (the recording) less the union of ``holes`` (unusable)."""

    def union(items: Iterable[tuple[float, float]]) -> list[tuple[float, float]]:
        merged: list[tuple[float, float]] = []
        for a, b in sorted((float(a), float(b)) for a, b in items if b > a):
            if merged and a <= merged[-1][1]:
                merged[-1] = (merged[-1][0], max(merged[-1][1], b))
            else:
                merged.append((a, b))
        return merged

    recorded, bad = union(spans), union(holes)
    total = sum(b - a for a, b in recorded)
    lost = 0.0
    for a, b in recorded:
        for c, d in bad:
            lost += max(0.0, min(b, d) - max(a, c))
    return total - lost, total


def measure_video(
    path: str | Any,
    *,
    fps: float | None = None,
    settings: QualitySettings | None = None,
    progress: Callable[[float], None] | None = None,
    frame_count: int = 0,
) -> tuple[list[FrameStats], float]:
    """(every frame's :class:`FrameStats`, the clip's fps) of the video at ``path``, decoded through
    :class:`core.perception.video.FrameSource` (its errors: :class:`core.perception.errors.ClipError`).

    The timestamp of each frame is the decoder's (``CAP_PROP_POS_MSEC`` after reading it). With ``progress``
    and the clip's ``frame_count`` known, ``progress(fraction)`` hears every 25 frames how far it has got (a
    long clip takes minutes to decode)."""
    from core.perception.video import FrameSource

    meter = FrameMeter(settings)
    out = []
    with FrameSource(path, fps=fps) as source:
        for index, frame in source.read():
            msec = float(source.capture.get(cv2.CAP_PROP_POS_MSEC))
            out.append(meter.measure(frame, index, msec / 1000.0 if np.isfinite(msec) else None))
            if progress is not None and frame_count > 0 and index % 25 == 0:
                progress(min(1.0, index / frame_count))
        return out, source.fps
