"""Motion gating: run the detector on a view (tile, crop or fisheye view) only where something may be there.

A long CCTV study spends most detector runs on parts of the frame where nothing moves and nothing is
expected. Per frame and per view the gate answers "run the detector here or not":

* **detect** a view when any of its pixels moved since the previous processed frame (at a reduced
  resolution: see :data:`HALVINGS`), or
* when a road user was detected in it during the last ``hold_s`` seconds (a pedestrian waiting at the
  kerb does not move but must still be seen: the detections are the "expected" signal), or
* when it has not been run for ``refresh_s`` seconds (a road user that stops unnoticed — or a parked one
  the view never saw move — is found at the next refresh, so a view's detections are never staler than
  that), and on the first frame (nothing is known yet);
* **skip** it otherwise. A skipped view gives no detections for that frame (the detections file is
  unchanged in form); the tracker coasts over short gaps.

Motion is measured by frame differencing (``method="diff"``): the frame, halved ``HALVINGS`` times (each
the mean of 2 × 2 pixels, which also averages away most codec and sensor noise) and made grey, against
the previous processed frame's; pixels differing by more than ``threshold`` grey levels move, and a
view moves when at least ``min_pixels`` of them (at the reduced scale) fall inside it.
``method="mog2"`` uses OpenCV's MOG2 background model on the same shrunk frames instead. Frame
differencing is the default: on vtest.avi and the rendered demo scenes it skipped as many tiles or
more, kept the same recall (MOG2 lost two fisheye people on the quiet scene) and cost about half as
much (0.45–0.7 against 1.1–1.4 ms per frame); a background model's one advantage, motion against a
learnt background, is what the hold and the refresh already cover (a road user that stopped).
docs/perception.md, *Motion gating*, has the measurements.

Times are seconds on the clip's clock (frame index ÷ fps), so the rule is the same at any stride.
Coordinates are frame pixels, corner convention (``(x1, y1, x2, y2)``, x2/y2 exclusive).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import NDArray

from .views import VirtualView

Rect = tuple[int, int, int, int]  # x1, y1, x2, y2 (integer pixel corners, x2/y2 exclusive)

#: Motion is measured on the frame halved this many times (1280 × 720 → 320 × 180): a 20-px pedestrian is
#: still 5 px tall there, and the gate costs about 0.4 ms per 720p frame.
HALVINGS = 2
#: Grey levels (0–255) a shrunk pixel must change by to count as moving: the 4 × 4 mean divides codec and sensor
#: noise by about 4; a walking pedestrian changes its pixels by tens.
THRESHOLD = 12
#: Moving shrunk pixels a view needs (2 → 32 full-size pixels: less than a 20-px pedestrian's outline shift).
MIN_PIXELS = 2
METHODS = ("diff", "mog2")


@dataclass(frozen=True)
class GateStats:
    """Counts over a clip: ``views_run`` of ``views_total`` view-frames, and why each ran."""

    views_total: int = 0
    views_run: int = 0
    by_motion: int = 0
    by_hold: int = 0
    by_refresh: int = 0

    @property
    def skipped_share(self) -> float:
        """Share of view-frames not run (0 when nothing was asked)."""
        return 1.0 - self.views_run / self.views_total if self.views_total else 0.0


class MotionGate:
    """The per-view decision for one camera's frames; feed it every processed frame in order.

    ``rects``: (V) views as frame-pixel rectangles (for a fisheye's virtual view, the rectangle bounding
    its footprint on the raw frame). ``width`` × ``height``: the frame size. ``refresh_s``: every view
    runs at least this often; ``hold_s``: a view keeps running this long after its last detection.
    Call :meth:`decide` with each frame, run the detector on the views it marks, then give the frame's
    detections to :meth:`observe`.
    """

    def __init__(
        self,
        rects: Sequence[Rect],
        width: int,
        height: int,
        *,
        refresh_s: float = 1.0,
        hold_s: float = 1.0,
        method: str = "diff",
        threshold: float = THRESHOLD,
        min_pixels: int = MIN_PIXELS,
    ) -> None:
        if method not in METHODS:
            raise ValueError(f"motion gate method must be one of {METHODS}, got {method!r}")
        if refresh_s <= 0 or hold_s < 0:
            raise ValueError(f"refresh_s must be > 0 and hold_s ≥ 0, got {refresh_s} and {hold_s}")
        self.rects = [tuple(int(v) for v in r) for r in rects]
        self.width, self.height = int(width), int(height)
        self.refresh_s, self.hold_s, self.method = float(refresh_s), float(hold_s), method
        self.threshold, self.min_pixels = float(threshold), int(min_pixels)
        self._sizes: list[tuple[int, int]] = []
        size = (self.width, self.height)
        for _ in range(HALVINGS):
            size = (max(1, (size[0] + 1) // 2), max(1, (size[1] + 1) // 2))
            self._sizes.append(size)
        self.small_size = size
        sx, sy = self.small_size[0] / self.width, self.small_size[1] / self.height
        # Each view's rectangle on the shrunk frame, at least one pixel, clipped to it.
        self._small_rects = [
            (
                min(max(int(np.floor(x1 * sx)), 0), self.small_size[0] - 1),
                min(max(int(np.floor(y1 * sy)), 0), self.small_size[1] - 1),
                max(min(int(np.ceil(x2 * sx)), self.small_size[0]), 1),
                max(min(int(np.ceil(y2 * sy)), self.small_size[1]), 1),
            )
            for x1, y1, x2, y2 in self.rects
        ]
        n = len(self.rects)
        self._last_run = np.full(n, -np.inf)
        self._last_seen = np.full(n, -np.inf)
        self._previous: NDArray[np.uint8] | None = None
        self._mog2 = (
            cv2.createBackgroundSubtractorMOG2(history=100, varThreshold=16, detectShadows=False)
            if method == "mog2"
            else None
        )
        self._stats = [0, 0, 0, 0, 0]

    @property
    def stats(self) -> GateStats:
        return GateStats(*self._stats)

    def moving(self, frame: NDArray[np.uint8]) -> NDArray[np.bool_]:
        """(V,) whether each view has moving pixels in ``frame`` ((H, W, 3) BGR or (H, W) grey uint8) against
        the previous frame given here (all True for the first one); updates the reference."""
        if frame.shape[:2] != (self.height, self.width):
            raise ValueError(f"frame of {frame.shape[1]}×{frame.shape[0]} for a {self.width}×{self.height} gate")
        # Halve twice, then grey: a bilinear halving is the exact mean of 2 × 2 pixels, so this is the 4 × 4 box mean
        # (within 1 grey level of area averaging) for 0.39 ms per 720p frame instead of 0.75 (grey + area, one
        # thread); one bilinear step to 1/4 would cost 0.19 ms but samples only half the pixels, and a road user
        # moving 1 px per frame then shows no motion on every other frame.
        small: NDArray[np.uint8] = frame
        for size in self._sizes:
            small = np.asarray(cv2.resize(small, size, interpolation=cv2.INTER_LINEAR), np.uint8)
        if small.ndim == 3:
            small = np.asarray(cv2.cvtColor(small, cv2.COLOR_BGR2GRAY), np.uint8)
        if self._mog2 is not None:
            first = self._previous is None
            mask = np.asarray(self._mog2.apply(small), np.uint8) > 0
            self._previous = small
            if first:
                return np.ones(len(self.rects), bool)
        else:
            previous, self._previous = self._previous, small
            if previous is None:
                return np.ones(len(self.rects), bool)
            mask = cv2.absdiff(small, previous) > self.threshold
        # Moving pixels per view from one integral image (a view is a rectangle: four look-ups).
        integral = cv2.integral(mask.astype(np.uint8))
        counts = np.array([integral[y2, x2] - integral[y1, x2] - integral[y2, x1] + integral[y1, x1]
                           for x1, y1, x2, y2 in self._small_rects], np.int64)  # fmt: skip
        return np.asarray(counts >= self.min_pixels, bool).reshape(len(self.rects))

    def decide(self, frame: NDArray[np.uint8], t: float) -> NDArray[np.bool_]:
        """(V,) True where the detector should run on ``frame`` (its time ``t`` in seconds); counts it as run."""
        moved = self.moving(frame)
        held = t - self._last_seen <= self.hold_s + 1e-9
        due = t - self._last_run >= self.refresh_s - 1e-9  # also every view at the first frame (-inf)
        run = moved | held | due
        self._last_run[run] = t
        n = len(self.rects)
        self._stats[0] += n
        self._stats[1] += int(run.sum())
        self._stats[2] += int(moved.sum())
        self._stats[3] += int((held & ~moved).sum())
        self._stats[4] += int((due & ~moved & ~held).sum())
        return run

    def observe(self, boxes: NDArray[np.floating], t: float) -> None:
        """The frame's kept detections, (N, 4) frame-pixel boxes, found at ``t``: each view a box overlaps holds."""
        b = np.asarray(boxes, np.float64).reshape(-1, 4)
        b = b[np.all(np.isfinite(b), axis=1)]
        if not len(b) or not self.rects:
            return
        r = np.asarray(self.rects, np.float64)
        overlaps = (
            (b[:, None, 0] < r[None, :, 2])
            & (b[:, None, 2] > r[None, :, 0])
            & (b[:, None, 1] < r[None, :, 3])
            & (b[:, None, 3] > r[None, :, 1])
        )
        self._last_seen[overlaps.any(axis=0)] = t


def footprint_rect(corners: NDArray[np.floating], width: int, height: int) -> Rect:
    """(N, 2) raw-frame points bounding a view's footprint (NaN rows ignored) → its integer rectangle,
    clipped to the frame; the whole frame when no point maps."""
    p = np.asarray(corners, np.float64).reshape(-1, 2)
    p = p[np.all(np.isfinite(p), axis=1)]
    if not len(p):
        return (0, 0, int(width), int(height))
    x1, y1 = np.floor(p.min(axis=0))
    x2, y2 = np.ceil(p.max(axis=0))
    x1, x2 = int(np.clip(x1, 0, width - 1)), int(np.clip(x2, 1, width))
    y1, y2 = int(np.clip(y1, 0, height - 1)), int(np.clip(y2, 1, height))
    return (x1, y1, max(x2, x1 + 1), max(y2, y1 + 1))


def view_footprint(view: VirtualView, width: int, height: int) -> Rect:
    """The raw-frame rectangle bounding a fisheye virtual view's border (what the gate watches for that view)."""
    w, h = view.size
    s = np.linspace(0.0, 1.0, 17)[:, None]
    zero, one = np.zeros_like(s), np.ones_like(s)
    border = np.concatenate([np.hstack([s, zero]), np.hstack([s, one]), np.hstack([zero, s]), np.hstack([one, s])])
    return footprint_rect(view.to_fisheye(border * [w, h]), width, height)
