"""Has the camera moved since it was calibrated? Frames of a clip against the calibration frame.

A camera bumped or re-aimed by a few pixels shifts every plan point its calibration gives. This module
compares frames sampled from a clip (start, middle, end and every few minutes) with the frame the
calibration was clicked on, through an image homography ``H`` (reference px → frame px):

1. SIFT features of both frames, matched with a ratio test, and a RANSAC homography (moving road users are
   outliers to the one motion of the background);
2. refined by ECC (``cv2.findTransformECC``) on the static background only: the pixels where the frame,
   warped back onto the reference through the feature homography, agrees with it (road users that moved
   between the two frames are masked out). ECC aligns to a few hundredths of a pixel where the features
   alone give a few tenths;
3. the shift is the largest displacement, under ``H``, of the study-area points (the calibration's image
   points, or the corners of its regions of interest): what a plan point of the study area moves by.

A camera that rotates is a homography of its undistorted image exactly (``K R K⁻¹``); one that translates
is one for the ground plane. The caller passes undistorted frames and points for a camera with a lens model
(:func:`carry_over_points` maps raw pixels through the lens).

Samples whose homographies agree (within the move threshold at the study-area points) form one *segment*
of the clip; a clip with two or more segments moved mid-clip, and the time of each move is found by
bisection between the last sample of one segment and the first of the next. A frame without enough texture
to match (flat, dark, fogged) is a clear "cannot tell" with its reason, never an error. :func:`moved_windows`
gives the clip time the camera spends away from its calibration, which the rates leave out like a dark minute.

Pure: numpy and OpenCV only.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import cv2
import numpy as np
from numpy.typing import NDArray

from core.geometry.camera import CameraModel, distort_points, undistort_points
from core.geometry.homography import apply_homography

FloatArray = NDArray[np.float64]
Image = NDArray[np.uint8]

#: A study area that moves by more than this many pixels flags the clip (issue 20: "~1 px").
MOVE_THRESHOLD_PX = 1.0
#: Matches consistent with the homography needed to tell anything.
MIN_INLIERS = 25
#: A frame whose grey levels vary less than this (standard deviation) has nothing to match.
MIN_CONTRAST = 4.0
#: RANSAC's reprojection threshold, px.
RANSAC_PX = 2.0
#: Lowe's ratio test.
RATIO = 0.75
#: ECC may move the feature estimate by at most this much at the study-area points (else it diverged).
ECC_MAX_CHANGE_PX = 1.5
#: A pixel whose grey level differs from the aligned reference by more than this is not static background.
STATIC_DIFF = 20
#: Sample a clip every this many seconds (besides its start, middle and end).
SAMPLE_EVERY_S = 120.0
#: The short reason of the time a camera spends away from its calibration (:func:`moved_windows`).
MOVED_REASON = "camera moved"
#: Bisection steps when locating a move (2¹⁴ frames: over 27 minutes at 10 fps, to the frame).
BISECT_STEPS = 14


@dataclass(frozen=True)
class ImageShift:
    """One frame against the reference.

    ``H``: (3, 3) homography, reference px → frame px, or None when it cannot tell (``reason`` says why);
    ``shift_px``: the largest displacement of the study-area points under ``H``; ``matches``/``inliers``:
    ratio-test matches and those RANSAC kept; ``refined``: whether ECC refined ``H``.
    """

    H: FloatArray | None
    shift_px: float | None
    matches: int
    inliers: int
    refined: bool = False
    reason: str = ""

    @property
    def known(self) -> bool:
        return self.H is not None


def _gray(image: Image) -> Image:
    if image.ndim == 3:
        return np.asarray(cv2.cvtColor(image, cv2.COLOR_BGR2GRAY), dtype=np.uint8)
    return np.asarray(image, dtype=np.uint8)


def frame_corners(width: int, height: int, inset: float = 0.1) -> FloatArray:
    """(4, 2) points ``inset`` of the way in from each corner of a ``width``×``height`` frame (px): the study
    area when nothing better is known."""
    dx, dy = inset * width, inset * height
    return np.asarray([[dx, dy], [width - dx, dy], [width - dx, height - dy], [dx, height - dy]], dtype=np.float64)


def _largest(distances: FloatArray) -> float:
    finite = distances[np.isfinite(distances)]
    return float(finite.max()) if finite.size else 0.0


def displacement_px(H: FloatArray, points: FloatArray, lens: CameraModel | None = None) -> float:
    """Largest distance (px) a point of ``points`` (N, 2) moves under ``H``; 0 for no points. With ``lens``, the
    points are raw px and ``H`` acts on undistorted px (:func:`carry_over_points`)."""
    if len(points) == 0:
        return 0.0
    return _largest(np.linalg.norm(carry_over_points(H, points, lens) - points, axis=1))


def homography_distance_px(a: FloatArray, b: FloatArray, points: FloatArray, lens: CameraModel | None = None) -> float:
    """Largest distance (px) between where ``a`` and ``b`` put the points (N, 2) (``lens``: as
    :func:`displacement_px`)."""
    if len(points) == 0:
        return 0.0
    return _largest(np.linalg.norm(carry_over_points(a, points, lens) - carry_over_points(b, points, lens), axis=1))


def _features(gray: Image, mask: Image | None) -> tuple[Any, Any]:
    sift: Any = cv2.SIFT_create(nfeatures=4000)  # type: ignore[attr-defined]  # the stubs lack it
    keypoints, descriptors = sift.detectAndCompute(gray, mask)
    return keypoints, descriptors


def reference_features(reference: Image, mask: Image | None = None) -> tuple[Any, Any]:
    """SIFT (keypoints, descriptors) of the reference (where ``mask`` is non-zero), for
    :func:`estimate_image_shift`."""
    return _features(_gray(reference), mask)


def _ecc_refine(reference: Image, frame: Image, H: FloatArray) -> FloatArray | None:
    """``H`` refined by ECC on the static background (module doc, step 2); None when ECC fails."""
    height, width = reference.shape[:2]
    # The frame sampled at H·x for every reference pixel x: the frame brought back onto the reference.
    inverse = cv2.WARP_INVERSE_MAP
    back = np.asarray(cv2.warpPerspective(frame, H, (width, height), flags=cv2.INTER_LINEAR | inverse))
    inside = np.asarray(
        cv2.warpPerspective(np.full_like(frame, 255), H, (width, height), flags=cv2.INTER_NEAREST | inverse)
    )
    diff = np.asarray(cv2.GaussianBlur(cv2.absdiff(back, reference), (0, 0), 2.0))
    agree = ((diff < STATIC_DIFF) & (inside > 0)).astype(np.uint8) * 255
    # Road users and the frame's edges grow a margin: their blur reaches the pixels next to them.
    static = np.asarray(cv2.erode(agree, np.ones((7, 7), np.uint8)), dtype=np.uint8)
    if np.count_nonzero(static) < 0.1 * static.size:
        return None
    # ECC's warp maps template (frame) coordinates to input (reference) coordinates: the inverse of H. Its mask
    # is of the input image.
    start = np.linalg.inv(H).astype(np.float32)
    start /= start[2, 2]
    criteria = (cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT, 60, 1e-6)
    try:
        _, warp = cv2.findTransformECC(frame, reference, start, cv2.MOTION_HOMOGRAPHY, criteria, static, 3)
    except cv2.error:
        return None
    refined = np.linalg.inv(np.asarray(warp, dtype=np.float64))
    return np.asarray(refined / refined[2, 2], dtype=np.float64)


def estimate_image_shift(
    reference: Image,
    frame: Image,
    points: FloatArray | None = None,
    *,
    mask: Image | None = None,
    refine: bool = True,
    reference_features: tuple[Any, Any] | None = None,
    lens: CameraModel | None = None,
) -> ImageShift:
    """How far ``frame`` moved from ``reference`` (module doc, steps 1–3).

    Args:
        reference: the calibration frame, (H, W, 3) BGR or (H, W) grey, uint8.
        frame: a frame of the same size.
        points: (N, 2) study-area points in reference px; None: :func:`frame_corners`.
        mask: optional (H, W) uint8, non-zero where features of the reference may be taken (the static
            background or the study area); the frame's features are taken everywhere.
        refine: refine by ECC (off: the feature estimate alone).
        reference_features: the reference's (keypoints, descriptors) from :func:`reference_features`, to compare
            many frames with one reference without finding its features again (``mask`` is then ignored).
        lens: for raw frames of a strongly distorted lens (a fisheye, whose undistorted picture is stretched beyond
            use at its edges): the features are found in the raw frames and their positions undistorted, ``H``
            is fitted on undistorted px (refined on the raw pixel error) and ``points`` are raw px; no ECC.
            None: the frames are used as they are (undistort a pinhole's frames first: ECC then refines).

    Returns:
        :class:`ImageShift`; ``H`` None with the reason when the frames have too little texture in common.
    """
    ref, cur = _gray(reference), _gray(frame)
    if ref.shape != cur.shape:
        return ImageShift(None, None, 0, 0, reason=f"the frame is {cur.shape[1]}×{cur.shape[0]}, the reference "
                          f"{ref.shape[1]}×{ref.shape[0]}")  # fmt: skip
    height, width = ref.shape
    pts = frame_corners(width, height) if points is None else np.asarray(points, dtype=np.float64).reshape(-1, 2)
    for name, image in (("calibration frame", ref), ("frame", cur)):
        if float(image.std()) < MIN_CONTRAST:
            return ImageShift(None, None, 0, 0, reason=f"the {name} is flat (no texture to match): cannot tell")
    features = reference_features if reference_features is not None else _features(ref, mask)
    matched = _matches(features, _features(cur, None), lens)
    if isinstance(matched, ImageShift):
        return matched
    src, dst, n_good = matched
    found, inlier_mask = cv2.findHomography(src, dst, cv2.RANSAC, RANSAC_PX, maxIters=5000, confidence=0.999)
    inliers = int(inlier_mask.sum()) if inlier_mask is not None else 0
    if found is None or inliers < MIN_INLIERS:
        return ImageShift(None, None, n_good, inliers, reason=f"only {inliers} matches agree on one motion: "
                          "cannot tell")  # fmt: skip
    H = np.asarray(found, dtype=np.float64)
    H = H / H[2, 2]
    refined = False
    if refine and lens is None:
        better = _ecc_refine(ref, cur, H)
        if better is not None and homography_distance_px(better, H, pts) <= ECC_MAX_CHANGE_PX:
            H, refined = better, True
    elif refine and lens is not None:
        keep = inlier_mask.ravel().astype(bool)
        better = _refine_through_lens(H, src.reshape(-1, 2)[keep], dst.reshape(-1, 2)[keep], lens)
        if better is not None and homography_distance_px(better, H, pts, lens) <= ECC_MAX_CHANGE_PX:
            H, refined = better, True
    return ImageShift(H, displacement_px(H, pts, lens), n_good, inliers, refined)


def _refine_through_lens(
    H: FloatArray, src_und: NDArray[np.float32], dst_und: NDArray[np.float32], lens: CameraModel
) -> FloatArray | None:
    """``H`` re-fitted on the RANSAC inliers by least squares of the *raw* pixel error (robust, soft L1 at 1 px):
    the homography fitted on undistorted points weighs the stretched edges of a fisheye far too much, where a
    pixel of the picture is many undistorted ones."""
    from scipy.optimize import least_squares

    src = np.asarray(src_und, dtype=np.float64)
    target = distort_points(lens, np.asarray(dst_und, dtype=np.float64))
    ok = np.all(np.isfinite(target), axis=1)
    if ok.sum() < MIN_INLIERS:
        return None
    src, target = src[ok], target[ok]

    def residuals(h: FloatArray) -> FloatArray:
        mapped = distort_points(lens, apply_homography(np.append(h, 1.0).reshape(3, 3), src)) - target
        return np.nan_to_num(mapped, nan=1e3).ravel()

    fit = least_squares(residuals, (H / H[2, 2]).ravel()[:8], loss="soft_l1", f_scale=1.0, x_scale="jac")
    if not fit.success:
        return None
    return np.asarray(np.append(fit.x, 1.0).reshape(3, 3), dtype=np.float64)


def _matches(
    reference: tuple[Any, Any], frame: tuple[Any, Any], lens: CameraModel | None
) -> tuple[NDArray[np.float32], NDArray[np.float32], int] | ImageShift:
    """(reference points, frame points) (N, 1, 2) of the ratio-test matches (undistorted with ``lens``) and how many
    matched; or the "cannot tell" :class:`ImageShift` when too few do."""
    (kp_ref, des_ref), (kp_cur, des_cur) = reference, frame
    if des_ref is None or des_cur is None or len(kp_ref) < MIN_INLIERS or len(kp_cur) < MIN_INLIERS:
        fewest = min(len(kp_ref or ()), len(kp_cur or ()))
        return ImageShift(None, None, 0, 0, reason=f"only {fewest} features found: too little texture to tell")
    pairs = cv2.BFMatcher(cv2.NORM_L2).knnMatch(des_ref, des_cur, k=2)
    good = [m[0] for m in pairs if len(m) == 2 and m[0].distance < RATIO * m[1].distance]
    if len(good) < MIN_INLIERS:
        return ImageShift(None, None, len(good), 0, reason=f"only {len(good)} features match: cannot tell")
    src = np.asarray([kp_ref[m.queryIdx].pt for m in good], dtype=np.float64).reshape(-1, 2)
    dst = np.asarray([kp_cur[m.trainIdx].pt for m in good], dtype=np.float64).reshape(-1, 2)
    if lens is not None:
        src, dst = undistort_points(lens, src), undistort_points(lens, dst)
        inside = np.all(np.isfinite(src), axis=1) & np.all(np.isfinite(dst), axis=1)
        src, dst = src[inside], dst[inside]
        if len(src) < MIN_INLIERS:
            return ImageShift(None, None, len(good), 0, reason=f"only {len(src)} matches inside the lens: cannot tell")
    return src.astype(np.float32).reshape(-1, 1, 2), dst.astype(np.float32).reshape(-1, 1, 2), len(good)


def sample_frames(frame_count: int, fps: float, every_s: float = SAMPLE_EVERY_S) -> list[int]:
    """Frame indices to compare: the first, the middle, the last and one every ``every_s`` seconds; [] for an
    empty clip."""
    if frame_count <= 0:
        return []
    step = max(1, round(every_s * fps)) if fps > 0 else frame_count
    wanted = {0, (frame_count - 1) // 2, frame_count - 1, *range(0, frame_count, step)}
    return sorted(wanted)


@dataclass(frozen=True)
class Sample:
    """One sampled frame (index, clip seconds) and its shift."""

    frame: int
    t_s: float
    shift: ImageShift
    shift_m: float | None = None


@dataclass(frozen=True)
class Segment:
    """Consecutive frames where the camera held one position: frames ``first``..``last`` (sampled ends; after
    bisection, the first and last frame of the position), ``H`` (reference → frame px), its shift in px and
    (with a plan mapping) in metres."""

    first: int
    last: int
    start_s: float
    end_s: float
    H: FloatArray
    shift_px: float
    shift_m: float | None

    @property
    def moved(self) -> bool:
        return self.shift_px > MOVE_THRESHOLD_PX


@dataclass(frozen=True)
class MotionReport:
    """A clip against its calibration frame.

    ``verdict``: ``"still"`` (every segment within the threshold), ``"moved"`` (one position, away from the
    calibration), ``"moved_mid_clip"`` (two or more positions; ``moves_s`` are the times, clip seconds, of
    the first frame of each new position) or ``"cannot_tell"`` (no sample could be matched: ``reason``).
    ``shift_px``/``shift_m``: the largest shift of any segment.
    """

    verdict: str
    samples: list[Sample]
    segments: list[Segment] = field(default_factory=list)
    moves_s: list[float] = field(default_factory=list)
    move_frames: list[int] = field(default_factory=list)
    shift_px: float | None = None
    shift_m: float | None = None
    reason: str = ""
    threshold_px: float = MOVE_THRESHOLD_PX

    @property
    def flagged(self) -> bool:
        return self.verdict in ("moved", "moved_mid_clip")

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready (lists and floats; NaN-free)."""
        return {
            "verdict": self.verdict,
            "flagged": self.flagged,
            "reason": self.reason,
            "threshold_px": self.threshold_px,
            "shift_px": self.shift_px,
            "shift_m": self.shift_m,
            "moves_s": self.moves_s,
            "move_frames": self.move_frames,
            "samples": [
                {
                    "frame": s.frame,
                    "t_s": s.t_s,
                    "shift_px": s.shift.shift_px,
                    "shift_m": s.shift_m,
                    "matches": s.shift.matches,
                    "inliers": s.shift.inliers,
                    "refined": s.shift.refined,
                    "reason": s.shift.reason,
                }
                for s in self.samples
            ],
            "segments": [
                {
                    "first": g.first,
                    "last": g.last,
                    "start_s": g.start_s,
                    "end_s": g.end_s,
                    "H": g.H.tolist(),
                    "shift_px": g.shift_px,
                    "shift_m": g.shift_m,
                    "moved": g.moved,
                }
                for g in self.segments
            ],
        }


PlanMap = Callable[[FloatArray], FloatArray]


def plan_shift_m(
    H: FloatArray, points: FloatArray, to_plan: PlanMap | None, lens: CameraModel | None = None
) -> float | None:
    """Largest distance (m) on the plan between where the calibration puts a study-area point and where it puts
    that point's new image position (``H`` applied): how far off every plan point of the moved camera is."""
    if to_plan is None or len(points) == 0:
        return None
    before, after = to_plan(points), to_plan(carry_over_points(H, points, lens))
    distance = np.linalg.norm(after - before, axis=1)
    distance = distance[np.isfinite(distance)]
    return float(distance.max()) if distance.size else None


def check_clip_motion(
    reference: Image,
    read_frame: Callable[[int], Image | None],
    *,
    frame_count: int,
    fps: float,
    points: FloatArray | None = None,
    to_plan: PlanMap | None = None,
    every_s: float = SAMPLE_EVERY_S,
    threshold_px: float = MOVE_THRESHOLD_PX,
    refine: bool = True,
    lens: CameraModel | None = None,
) -> MotionReport:
    """Compare the clip's sampled frames with ``reference`` (module doc).

    Args:
        reference: the calibration frame (BGR or grey uint8).
        read_frame: frame index → that frame of the clip (same size as ``reference``), or None when it cannot
            be decoded.
        frame_count, fps: the clip's length in frames and its frame rate (frames/s).
        points: (N, 2) study-area points, reference px; None: the frame's inset corners.
        to_plan: (N, 2) reference px → (N, 2) plan metres (the calibration); None: no metres.
        every_s: seconds between samples (besides start, middle and end).
        threshold_px: a segment shifted by more than this is a move.
        refine: ECC refinement (see :func:`estimate_image_shift`).
        lens: raw frames of a strongly distorted lens (see :func:`estimate_image_shift`); ``points`` and
            ``to_plan``'s input are then raw px.
    """
    height, width = reference.shape[:2]
    pts = frame_corners(width, height) if points is None else np.asarray(points, dtype=np.float64).reshape(-1, 2)

    features = reference_features(reference) if float(_gray(reference).std()) >= MIN_CONTRAST else None

    def measure(index: int) -> ImageShift:
        frame = read_frame(index)
        if frame is None:
            return ImageShift(None, None, 0, 0, reason=f"frame {index} could not be decoded")
        return estimate_image_shift(reference, frame, pts, refine=refine, reference_features=features, lens=lens)

    samples = []
    for index in sample_frames(frame_count, fps, every_s):
        shift = measure(index)
        metres = plan_shift_m(shift.H, pts, to_plan, lens) if shift.H is not None else None
        samples.append(Sample(index, index / fps if fps > 0 else 0.0, shift, metres))
    known = [s for s in samples if s.shift.H is not None]
    if not samples:
        return MotionReport("cannot_tell", samples, reason="the clip has no frames", threshold_px=threshold_px)
    if not known:
        reasons = sorted({s.shift.reason for s in samples})
        return MotionReport("cannot_tell", samples, reason="; ".join(reasons), threshold_px=threshold_px)
    groups = _positions(known, pts, threshold_px, lens)
    segments, moves = _segments(groups, measure, pts, frame_count, fps, to_plan, lens)
    shift_px = max(g.shift_px for g in segments)
    in_metres = [g.shift_m for g in segments if g.shift_m is not None]
    if len(segments) > 1:
        verdict = "moved_mid_clip"
    elif shift_px > threshold_px:
        verdict = "moved"
    else:
        verdict = "still"
    unknown = [s for s in samples if s.shift.H is None]
    reason = f"{len(unknown)} of {len(samples)} sampled frames could not be matched" if unknown else ""
    return MotionReport(
        verdict,
        samples,
        segments,
        [m / fps if fps > 0 else 0.0 for m in moves],
        moves,
        shift_px,
        max(in_metres) if in_metres else None,
        reason,
        threshold_px,
    )


def _positions(
    known: Sequence[Sample], pts: FloatArray, threshold_px: float, lens: CameraModel | None
) -> list[list[Sample]]:
    """The matched samples in runs of one camera position: a sample more than ``threshold_px`` from its run's
    first starts a new run."""
    groups: list[list[Sample]] = [[known[0]]]
    for sample in known[1:]:
        anchor = groups[-1][0].shift.H
        assert anchor is not None and sample.shift.H is not None
        if homography_distance_px(sample.shift.H, anchor, pts, lens) > threshold_px:
            groups.append([sample])
        else:
            groups[-1].append(sample)
    return groups


def _segments(
    groups: Sequence[Sequence[Sample]],
    measure: Callable[[int], ImageShift],
    pts: FloatArray,
    frame_count: int,
    fps: float,
    to_plan: PlanMap | None,
    lens: CameraModel | None,
) -> tuple[list[Segment], list[int]]:
    """One :class:`Segment` per run, the frames between runs searched for each move; (segments, move frames)."""
    firsts, lasts = [g[0].frame for g in groups], [g[-1].frame for g in groups]
    moves: list[int] = []
    for k in range(1, len(groups)):
        moves.append(_bisect(measure, lasts[k - 1], firsts[k], _best(groups[k - 1]), _best(groups[k]), pts, lens))
        lasts[k - 1], firsts[k] = moves[-1] - 1, moves[-1]
    segments = []
    for k, group in enumerate(groups):
        H = _best(group)
        first = 0 if k == 0 else firsts[k]
        last = frame_count - 1 if k == len(groups) - 1 else lasts[k]
        seconds = (first / fps, last / fps) if fps > 0 else (0.0, 0.0)
        segments.append(
            Segment(first, last, *seconds, H, displacement_px(H, pts, lens), plan_shift_m(H, pts, to_plan, lens))
        )
    return segments, moves


def _best(group: Sequence[Sample]) -> FloatArray:
    """The homography of the group's sample with the most inliers (the best-supported estimate)."""
    H = max(group, key=lambda s: s.shift.inliers).shift.H
    assert H is not None
    return H


def _bisect(
    measure: Callable[[int], ImageShift],
    lo: int,
    hi: int,
    before: FloatArray,
    after: FloatArray,
    pts: FloatArray,
    lens: CameraModel | None,
) -> int:
    """The first frame in ``(lo, hi]`` at the ``after`` position (frame ``lo`` is at ``before``, ``hi`` at
    ``after``); a frame that cannot be matched ends the search at the interval reached so far."""
    for _ in range(BISECT_STEPS):
        if hi - lo <= 1:
            break
        mid = (lo + hi) // 2
        shift = measure(mid)
        if shift.H is None:
            break
        if homography_distance_px(shift.H, before, pts, lens) <= homography_distance_px(shift.H, after, pts, lens):
            lo = mid
        else:
            hi = mid
    return hi


def moved_windows(segments: Sequence[tuple[int, bool]], *, frame_count: int, fps: float) -> list[tuple[float, float]]:
    """The clip seconds ``[start_s, end_s)`` its camera spends away from its calibration: time not usable for that
    camera (``video_ingest.footage_coverage``, reason :data:`MOVED_REASON`), since its road users land metres off.

    Args:
        segments: each position of the camera in clip order, ``(first frame, moved)`` (a :class:`Segment`'s
            ``first`` and ``moved``, as ``MotionReport.as_dict()`` stores them; the first one starts at frame 0).
        frame_count, fps: the clip's length in frames and its frame rate (frames/s).

    A position spans from its first frame to the next position's first frame (the last one to the clip's end,
    ``frame_count / fps``), on the nominal clock ``frame / fps`` the quality windows use. So "moved" (one position,
    moved) is the whole clip, and a move at frame ``k`` to a moved position is ``[k / fps, end)``. A later move back
    to within the threshold of the calibration makes its position usable again: the calibration fits there as well
    as in a "still" clip. Adjacent moved positions are one window. No positions, no frames or no frame rate: [].
    """
    if fps <= 0 or frame_count <= 0:
        return []
    end = frame_count / fps
    out: list[tuple[float, float]] = []
    for k, (first, moved) in enumerate(segments):
        if not moved:
            continue
        start = 0.0 if k == 0 else min(max(first / fps, 0.0), end)
        stop = min(max(segments[k + 1][0] / fps, start), end) if k + 1 < len(segments) else end
        if out and out[-1][1] == start:
            out[-1] = (out[-1][0], stop)
        elif stop > start:
            out.append((start, stop))
    return out


def carry_over_points(H: FloatArray, raw_px: FloatArray, lens: CameraModel | None = None) -> FloatArray:
    """The calibration's raw image points (N, 2) where the moved camera sees them: through the lens model to
    undistorted px (``H`` is estimated on undistorted frames when a lens is known), ``H``, and back to raw px.
    Rows that cannot be mapped are NaN."""
    und = undistort_points(lens, np.asarray(raw_px, dtype=np.float64).reshape(-1, 2))
    return distort_points(lens, apply_homography(H, und))
