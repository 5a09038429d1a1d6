"""Did the real models find the rendered road users? Image-level recall per camera.

For each camera frame, every true road user is projected into the image (a person's 0.5 m ×
0.5 m × stature box, a vehicle's 3-D box) and counts as *in view* when at least half its box
lies in the frame and it is at least ``min_height_px`` tall. A detection of the same group
(person / vehicle) finds it when the boxes overlap with IoU ≥ ``min_iou`` (greedy, best IoU
first, one-to-one). Occlusion is not modelled here: a road user hidden behind another counts
as in view (so recall is a lower bound for what is visible).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from core.classes import PERSON

from ..agents import Population
from ..cameras import CameraRig
from .extract import box_iou
from .scene import States, _box_corners

FloatArray = npt.NDArray[np.float64]

HEIGHT_BINS = (0.0, 40.0, 80.0, np.inf)


@dataclass(frozen=True)
class Recall:
    """Counts of one camera: ``in_view``, ``found`` per group ("person", "vehicle") and per
    height bin (``HEIGHT_BINS``), plus ``false`` detections that matched nothing."""

    camera: str
    in_view: dict[str, list[int]]
    found: dict[str, list[int]]
    false: dict[str, int]

    def rate(self, group: str) -> float:
        """Recall of ``group`` over all heights (NaN when nothing was in view)."""
        n = sum(self.in_view[group])
        return sum(self.found[group]) / n if n else float("nan")


def true_boxes(rig: CameraRig, pop: Population, states: States, t: float) -> tuple[FloatArray, npt.NDArray[np.int64]]:
    """Projected boxes (N, 4) x1, y1, x2, y2 (unclipped) and groups (N,) (0 person, 1 vehicle)
    of the road users present at ``t``; rows with a point the lens cannot image are NaN."""
    users, xy, heading, _ = states.at(t)
    boxes = np.full((users.size, 4), np.nan)
    for j, u in enumerate(users):
        dims = pop.dims[u] if pop.cls[u] != PERSON else np.array([0.5, 0.5, pop.dims[u, 2]])
        px, _ = rig.project(_box_corners(xy[j], float(heading[j]), dims))
        if np.all(np.isfinite(px)):
            boxes[j] = [*px.min(axis=0), *px.max(axis=0)]
    return boxes, (pop.cls[users] != PERSON).astype(np.int64)


def camera_recall(
    rig: CameraRig,
    pop: Population,
    states: States,
    records: Iterable[Mapping[str, Any]],
    *,
    min_height_px: tuple[float, float] = (20.0, 14.0),
    min_iou: float = 0.3,
) -> Recall:
    """Recall of detections-file ``records`` of ``rig``'s clip (frame numbers from 0 at the clip's
    start) against the truth; see the module docstring."""
    w, h = rig.image_size
    groups = ("person", "vehicle")
    in_view = {g: [0] * (len(HEIGHT_BINS) - 1) for g in groups}
    found = {g: [0] * (len(HEIGHT_BINS) - 1) for g in groups}
    false = dict.fromkeys(groups, 0)
    for rec in records:
        t = rig.start_s + int(rec["frame"]) / rig.fps
        boxes, grp = true_boxes(rig, pop, states, t)
        ok = np.all(np.isfinite(boxes), axis=1)
        clipped = np.column_stack(
            [boxes[:, 0].clip(0, w), boxes[:, 1].clip(0, h), boxes[:, 2].clip(0, w), boxes[:, 3].clip(0, h)]
        )
        area = np.maximum((boxes[:, 2] - boxes[:, 0]) * (boxes[:, 3] - boxes[:, 1]), 1e-9)
        inside = np.maximum(clipped[:, 2] - clipped[:, 0], 0) * np.maximum(clipped[:, 3] - clipped[:, 1], 0) / area
        height = boxes[:, 3] - boxes[:, 1]
        ok &= (inside >= 0.5) & (height >= np.where(grp == 0, *min_height_px))
        det = [(o["box"], 0 if o["class"] == "person" else 1) for o in rec["objects"] if o["class"] != "bicycle"]
        for g, name in enumerate(groups):
            tb = clipped[ok & (grp == g)]
            th = height[ok & (grp == g)]
            db = np.array([b for b, dg in det if dg == g], np.float64).reshape(-1, 4)
            matched = np.zeros(len(tb), bool)
            used = np.zeros(len(db), bool)
            if len(tb) and len(db):
                iou = box_iou(tb, db)
                for flat in np.argsort(-iou, axis=None):
                    i, j = np.unravel_index(flat, iou.shape)
                    if iou[i, j] < min_iou:
                        break
                    if not matched[i] and not used[j]:
                        matched[i] = used[j] = True
            bins = np.digitize(th, HEIGHT_BINS) - 1
            for b in range(len(HEIGHT_BINS) - 1):
                in_view[name][b] += int(np.count_nonzero(bins == b))
                found[name][b] += int(np.count_nonzero(matched & (bins == b)))
            false[name] += int(np.count_nonzero(~used))
    return Recall(rig.name, in_view, found, false)


def recall_markdown(results: list[Recall]) -> str:
    """A markdown table of recall per camera and group, with the counts by height."""
    lines = [
        "| camera | group | in view | found | recall | < 40 px | 40–80 px | ≥ 80 px | unmatched detections |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in results:
        for g in ("person", "vehicle"):
            cells = [f"{f}/{n}" for f, n in zip(r.found[g], r.in_view[g], strict=True)]
            lines.append(
                f"| {r.camera} | {g} | {sum(r.in_view[g])} | {sum(r.found[g])} | {r.rate(g):.3f} | "
                + " | ".join(cells)
                + f" | {r.false[g]} |"
            )
    return "\n".join(lines)
