"""Detection and tracking metrics on the plan, frame by frame.

A *frame set* is a list of per-frame matching problems: true road users and predictions, each
with an id, a plan position, a kind (0 pedestrian, 1 vehicle: every other class) and whether it
lies inside the study area. A prediction and a true road user can match when they are of the
same kind and at most ``gate_m[kind]`` apart (default 1 m for pedestrians, 2 m for vehicles).

Implemented here, clearly and without dependencies:

* detection precision, recall, F1 (per frame, Hungarian on distance);
* CLEAR MOT (Bernardin & Stiefelhagen 2008): matches kept from the previous frame while within
  the gate, the rest by Hungarian; MOTA = 1 - (FN + FP + IDSW) / GT; id switches;
* IDF1 (Ristani et al. 2016): one global truth-to-track assignment maximising the frames they
  agree on;
* HOTA (Luiten et al. 2021), following TrackEval's algorithm, with the similarity
  ``max(0, 1 - d / gate_m)`` in place of box IoU, averaged over alpha = 0.05 .. 0.95.

Inside/outside: true road users outside the area and predictions outside it are "don't care":
a prediction matched to a true road user outside the area, or lying outside unmatched, counts
neither way.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from scipy.optimize import linear_sum_assignment

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]
BoolArray = npt.NDArray[np.bool_]

DEFAULT_GATES = (1.0, 2.0)


@dataclass(frozen=True, eq=False)
class Frame:
    """One frame's matching problem (G true road users, P predictions).

    Attributes:
        gt_id: (G,) ids. gt_xy: (G, 2) metres. gt_kind: (G,) 0/1. gt_in: (G,) inside the area.
        pr_id: (P,) ids. pr_xy: (P, 2). pr_kind: (P,). pr_in: (P,).
    """

    gt_id: IntArray
    gt_xy: FloatArray
    gt_kind: IntArray
    gt_in: BoolArray
    pr_id: IntArray
    pr_xy: FloatArray
    pr_kind: IntArray
    pr_in: BoolArray


def _dist(f: Frame, gates: tuple[float, float]) -> tuple[FloatArray, BoolArray]:
    d = np.linalg.norm(f.gt_xy[:, None, :] - f.pr_xy[None, :, :], axis=2)
    ok = (f.gt_kind[:, None] == f.pr_kind[None, :]) & (d <= np.array(gates)[f.gt_kind][:, None])
    return d, ok


def _match(d: FloatArray, ok: BoolArray) -> tuple[IntArray, IntArray]:
    if d.size == 0:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    cost = np.where(ok, d, 1e6)
    r, c = linear_sum_assignment(cost)
    good = ok[r, c]
    return r[good].astype(np.int64), c[good].astype(np.int64)


@dataclass(frozen=True)
class DetectionScores:
    """Counts and rates; ``pairs`` are (frame, gt row, prediction row) of the true positives."""

    tp: int
    fp: int
    fn: int
    pairs: list[tuple[int, int, int]]

    @property
    def precision(self) -> float:
        """TP / (TP + FP)."""
        return self.tp / max(self.tp + self.fp, 1)

    @property
    def recall(self) -> float:
        """TP / (TP + FN)."""
        return self.tp / max(self.tp + self.fn, 1)

    @property
    def f1(self) -> float:
        """Harmonic mean of precision and recall."""
        p, r = self.precision, self.recall
        return 2 * p * r / (p + r) if p + r > 0 else 0.0


def _count(f: Frame, r: IntArray, c: IntArray) -> tuple[int, int, int, IntArray, IntArray]:
    """TP, FP, FN of one frame given matches, honouring don't-care rules; also the TP pairs."""
    inside = f.gt_in[r]
    tp = int(np.count_nonzero(inside))
    matched_pr = np.zeros(f.pr_id.size, bool)
    matched_pr[c] = True
    fp = int(np.count_nonzero(~matched_pr & f.pr_in))
    matched_gt = np.zeros(f.gt_id.size, bool)
    matched_gt[r] = True
    fn = int(np.count_nonzero(~matched_gt & f.gt_in))
    return tp, fp, fn, r[inside], c[inside]


def detection_scores(frames: list[Frame], gates: tuple[float, float] = DEFAULT_GATES) -> DetectionScores:
    """Precision/recall/F1 with an independent optimal matching in each frame."""
    tp = fp = fn = 0
    pairs: list[tuple[int, int, int]] = []
    for k, f in enumerate(frames):
        d, ok = _dist(f, gates)
        r, c = _match(d, ok)
        a, b, e, rr, cc = _count(f, r, c)
        tp, fp, fn = tp + a, fp + b, fn + e
        pairs.extend((k, int(i), int(j)) for i, j in zip(rr, cc, strict=True))
    return DetectionScores(tp, fp, fn, pairs)


@dataclass(frozen=True)
class ClearMot:
    """CLEAR MOT counts; ``pairs`` as in :class:`DetectionScores`."""

    tp: int
    fp: int
    fn: int
    id_switches: int
    n_gt: int
    pairs: list[tuple[int, int, int]]
    vehicle_id_switches: int = 0

    @property
    def mota(self) -> float:
        """1 - (FN + FP + IDSW) / GT."""
        return 1.0 - (self.fn + self.fp + self.id_switches) / max(self.n_gt, 1)


def clear_mot(frames: list[Frame], gates: tuple[float, float] = DEFAULT_GATES) -> ClearMot:
    """CLEAR MOT with match persistence (see the module docstring)."""
    tp = fp = fn = sw = n_gt = sw_vehicle = 0
    last: dict[int, int] = {}  # gt id -> last matched prediction id
    pairs: list[tuple[int, int, int]] = []
    for k, f in enumerate(frames):
        d, ok = _dist(f, gates)
        cost = np.where(ok, d, 1e6)
        # Keep last frame's correspondences that are still valid: make them (almost) free.
        for i, g in enumerate(f.gt_id.tolist()):
            if g in last:
                j = np.nonzero(f.pr_id == last[g])[0]
                if j.size and ok[i, j[0]]:
                    cost[i, j[0]] = -1.0
        if cost.size:
            r, c = linear_sum_assignment(cost)
            good = ok[r, c]
            r, c = r[good], c[good]
        else:
            r = c = np.zeros(0, np.int64)
        a, b, e, rr, cc = _count(f, r, c)
        tp, fp, fn = tp + a, fp + b, fn + e
        n_gt += int(np.count_nonzero(f.gt_in))
        for i, j in zip(rr.tolist(), cc.tolist(), strict=True):
            g, h = int(f.gt_id[i]), int(f.pr_id[j])
            if g in last and last[g] != h:
                sw += 1
                sw_vehicle += int(f.gt_kind[i] == 1)
            pairs.append((k, i, j))
        for i, j in zip(r.tolist(), c.tolist(), strict=True):
            last[int(f.gt_id[i])] = int(f.pr_id[j])
    return ClearMot(tp, fp, fn, sw, n_gt, pairs, sw_vehicle)


def _ids(frames: list[Frame]) -> tuple[dict[int, int], dict[int, int]]:
    g: dict[int, int] = {}
    p: dict[int, int] = {}
    for f in frames:
        for v in f.gt_id[f.gt_in].tolist():
            g.setdefault(int(v), len(g))
        for v in f.pr_id.tolist():
            p.setdefault(int(v), len(p))
    return g, p


def idf1(frames: list[Frame], gates: tuple[float, float] = DEFAULT_GATES) -> float:
    """IDF1 over true road users inside the area and all predictions inside it."""
    g_ix, p_ix = _ids(frames)
    agree = np.zeros((len(g_ix), len(p_ix)))
    n_gt = n_pr = 0
    for f in frames:
        _, ok = _dist(f, gates)
        gi = np.array([g_ix.get(int(v), -1) for v in f.gt_id], np.int64)
        pi = np.array([p_ix[int(v)] for v in f.pr_id], np.int64)
        ok &= (gi >= 0)[:, None] & f.gt_in[:, None] & f.pr_in[None, :]
        r, c = np.nonzero(ok)
        np.add.at(agree, (gi[r], pi[c]), 1.0)
        n_gt += int(np.count_nonzero(f.gt_in))
        n_pr += int(np.count_nonzero(f.pr_in))
    if agree.size == 0:
        return 0.0
    r, c = linear_sum_assignment(-agree)
    idtp = float(agree[r, c].sum())
    return 2 * idtp / max(n_gt + n_pr, 1)


def hota(frames: list[Frame], gates: tuple[float, float] = DEFAULT_GATES) -> dict[str, float]:
    """HOTA, DetA, AssA and LocA averaged over alpha = 0.05, 0.10, ..., 0.95.

    Only true road users inside the area and predictions inside it take part (TrackEval has no
    don't-care regions for this metric, so this is the honest restriction).
    """
    alphas = np.arange(0.05, 0.99, 0.05)
    g_ix, p_ix = _ids(frames)
    ng, npr = len(g_ix), len(p_ix)
    sims: list[tuple[IntArray, IntArray, FloatArray]] = []
    potential = np.zeros((ng, npr))
    g_count = np.zeros(ng)
    p_count = np.zeros(npr)
    n_gt_det = n_pr_det = 0
    for f in frames:
        gm, pm = f.gt_in, f.pr_in
        gi = np.array([g_ix[int(v)] for v in f.gt_id[gm]], np.int64)
        pi = np.array([p_ix[int(v)] for v in f.pr_id[pm]], np.int64)
        d = np.linalg.norm(f.gt_xy[gm][:, None] - f.pr_xy[pm][None], axis=2)
        same = f.gt_kind[gm][:, None] == f.pr_kind[pm][None, :]
        s = np.where(same, np.clip(1.0 - d / np.array(gates)[f.gt_kind[gm]][:, None], 0.0, 1.0), 0.0)
        denom = s.sum(0)[None, :] + s.sum(1)[:, None] - s
        with np.errstate(invalid="ignore", divide="ignore"):
            s_iou = np.where(denom > 1e-12, s / np.where(denom > 1e-12, denom, 1.0), 0.0)
        potential[gi[:, None], pi[None, :]] += s_iou
        g_count[gi] += 1
        p_count[pi] += 1
        n_gt_det += gi.size
        n_pr_det += pi.size
        sims.append((gi, pi, s))
    global_score = potential / np.maximum(g_count[:, None] + p_count[None, :] - potential, 1e-12)
    tp = np.zeros(alphas.size)
    loc = np.zeros(alphas.size)
    matches = np.zeros((alphas.size, ng, npr))
    for gi, pi, s in sims:
        if s.size == 0:
            continue
        score = global_score[gi[:, None], pi[None, :]] * s
        r, c = linear_sum_assignment(-score)
        for a, alpha in enumerate(alphas):
            ok = s[r, c] >= alpha - 1e-10
            tp[a] += np.count_nonzero(ok)
            loc[a] += s[r[ok], c[ok]].sum()
            np.add.at(matches[a], (gi[r[ok]], pi[c[ok]]), 1.0)
    fn = n_gt_det - tp
    fp = n_pr_det - tp
    det_a = tp / np.maximum(tp + fn + fp, 1)
    ass_a = np.zeros(alphas.size)
    for a in range(alphas.size):
        m = matches[a]
        ass = m / np.maximum(g_count[:, None] + p_count[None, :] - m, 1)
        ass_a[a] = (m * ass).sum() / max(tp[a], 1)
    h = np.sqrt(det_a * ass_a)
    return {
        "HOTA": float(h.mean()),
        "DetA": float(det_a.mean()),
        "AssA": float(ass_a.mean()),
        "LocA": float((loc / np.maximum(tp, 1)).mean()),
    }
