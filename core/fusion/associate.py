"""Across-camera association per time slot: one fused observation per road user.

The common clock is cut into slots of ``1 / rate_hz`` seconds (slot ``k`` is centred on
``origin_s + k / rate_hz``); each camera contributes the frame that falls in a slot. Cameras
are merged one after the other (in the order of the table's cameras): the detections of the
next camera are matched to the clusters built so far by a globally optimal assignment
(Hungarian, :func:`scipy.optimize.linear_sum_assignment`) on the squared Mahalanobis distance,
within the same class group (see :data:`core.classes.CLASS_GROUP`), gated twice: by a distance in
metres per class and by a chi-square bound on the Mahalanobis distance. Unmatched detections
open new clusters. A fused position is the inverse-covariance-weighted mean of the members,
``x = (sum S_i^-1)^-1 sum S_i^-1 x_i``, with covariance ``(sum S_i^-1)^-1``.

Merging camera by camera is the usual approximation of the (NP-hard) multi-dimensional
assignment; each step is optimal. The work is vectorised over all slots at once: candidate
pairs come from a sort by (slot, group), and the Hungarian solver only runs on the slots whose
gated pairs are ambiguous (a detection or cluster with two candidates), which are few.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import linear_sum_assignment

from ..classes import CLASS_GROUP, CLASSES, per_class
from .detections import BoolArray, DetectionTable, FloatArray, IntArray
from .projection import PlanDetections
from .stamps import rate_of_stamps

#: Chi-square 99.9 % bound for 2 degrees of freedom.
CHI2_2DOF_999 = 13.82


@dataclass(frozen=True)
class AssociationConfig:
    """Settings of :func:`associate`.

    Attributes:
        gate_m: largest distance (metres) between a cluster and a detection, per class; the
            seed used 10 px (pedestrians) and 25 px (vehicles) on an aerial image.
        mahalanobis_gate: largest squared Mahalanobis distance (chi-square, 2 dof).
        rate_hz: slot rate; None = the median frame rate of the fastest camera.
        origin_s: common-clock time of slot 0's centre.
    """

    gate_m: dict[str, float] = field(
        default_factory=lambda: {"person": 1.0, "bicycle": 1.5, "motorcycle": 1.5, "car": 2.5, "bus": 4.0, "truck": 3.5}
    )
    mahalanobis_gate: float = CHI2_2DOF_999
    rate_hz: float | None = None
    origin_s: float = 0.0


@dataclass(frozen=True, eq=False)
class FusedObservations:
    """Clusters of detections, one per road user per slot (C rows, sorted by slot).

    Attributes:
        slot: (C,) int64 slot index; ``t_slot = origin_s + slot / rate_hz``.
        t: (C,) float64 mean capture time of the members, seconds.
        xy: (C, 2) float64 fused plan position, metres.
        cov: (C, 2, 2) float64 its covariance, square metres.
        cls: (C,) int64 class by score-weighted vote of the members.
        group: (C,) int64 class group.
        score: (C,) float64 ``1 - prod(1 - score_i)``: the chance at least one member is right.
        cameras: (C,) int64 bit mask of the contributing cameras (bit i = table camera i).
        n_members: (C,) int64 number of detections fused.
        member_cluster: (N,) int64 for each table row, its cluster, or -1 (invalid detection).
        rate_hz, origin_s: the slot grid.
    """

    slot: IntArray
    t: FloatArray
    xy: FloatArray
    cov: FloatArray
    cls: IntArray
    group: IntArray
    score: FloatArray
    cameras: IntArray
    n_members: IntArray
    member_cluster: IntArray
    rate_hz: float
    origin_s: float

    def __len__(self) -> int:
        return int(self.slot.shape[0])


def infer_rate(table: DetectionTable) -> float:
    """Frame rate (Hz) of the fastest camera; 15 Hz when no camera has two frames.

    A camera's rate is its frames' span over their time span (frame numbers and common-clock seconds of its
    first and last frame), not the median step: stamps written to 4 decimals make the steps of a 15-fps clip
    0.0667 and 0.0666 s, whose median (0.0667 s) put the slot grid 0.03 % slow, so over 180 s the camera's
    frames drifted 1.4 slots and two of them fell into one slot (in an hour of 30-fps footage stamped to
    6 decimals, about one frame). The median step is the answer only where the span disagrees with it by
    more than 1 % (a clip whose numbering restarts, or a stamp that jumps).
    """
    rates = []
    for ci in range(len(table.cameras)):
        mine = table.frame_camera == ci
        t, number = table.frame_t[mine], table.frame_number[mine]
        if t.size < 2:
            continue
        by_step = 1.0 / float(np.median(np.diff(t)))
        by_span = rate_of_stamps(number, t)
        rates.append(by_span if by_span is not None and abs(by_span - by_step) <= 0.01 * by_step else by_step)
    return max(rates) if rates else 15.0


def slot_of(t: FloatArray, rate_hz: float, origin_s: float) -> IntArray:
    """(N,) slot index of common-clock times ``t`` (N,)."""
    out: IntArray = np.rint((t - origin_s) * rate_hz).astype(np.int64)
    return out


def _inv2(m: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Inverse and determinant of stacked 2x2 matrices (..., 2, 2)."""
    det = m[..., 0, 0] * m[..., 1, 1] - m[..., 0, 1] * m[..., 1, 0]
    inv = np.empty_like(m)
    inv[..., 0, 0] = m[..., 1, 1]
    inv[..., 1, 1] = m[..., 0, 0]
    inv[..., 0, 1] = -m[..., 0, 1]
    inv[..., 1, 0] = -m[..., 1, 0]
    return inv / det[..., None, None], det


def _pairs(key_a: IntArray, key_b: IntArray) -> tuple[IntArray, IntArray]:
    """All (i, j) with ``key_a[i] == key_b[j]``; both keys must be sorted ascending."""
    keys, na = np.unique(key_a, return_counts=True)
    lo = np.searchsorted(key_b, keys, side="left")
    nb = np.searchsorted(key_b, keys, side="right") - lo
    per_i = np.repeat(nb, na)  # partner count of each a-row (a sorted, so rows of a key are contiguous)
    total = int(per_i.sum())
    if total == 0:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    i = np.repeat(np.arange(key_a.size), per_i)
    start_b = np.repeat(np.repeat(lo, na), per_i)
    ramp = np.arange(total) - np.repeat(np.cumsum(per_i) - per_i, per_i)
    return i, start_b + ramp


def _resolve(ci: IntArray, dj: IntArray, cost: FloatArray, n_c: int, n_d: int, key: IntArray) -> BoolArray:
    """Choose gated pairs so that each cluster and detection is used at most once, optimally.

    Pairs whose cluster and detection have no other gated partner are taken as they are; the
    Hungarian solver runs once per key (slot, group) that has an ambiguous pair.
    """
    keep = np.zeros(ci.size, dtype=bool)
    if ci.size == 0:
        return keep
    deg_c = np.bincount(ci, minlength=n_c)
    deg_d = np.bincount(dj, minlength=n_d)
    simple = (deg_c[ci] == 1) & (deg_d[dj] == 1)
    keep[simple] = True
    hard = np.nonzero(~simple)[0]
    if hard.size == 0:
        return keep
    order = hard[np.argsort(key[hard], kind="stable")]
    bounds = np.r_[0, np.nonzero(np.diff(key[order]))[0] + 1, order.size]
    for a, b in itertools.pairwise(bounds):
        idx = order[a:b]
        rows, r_inv = np.unique(ci[idx], return_inverse=True)
        cols, c_inv = np.unique(dj[idx], return_inverse=True)
        mat = np.full((rows.size, cols.size), 1e9)
        mat[r_inv, c_inv] = cost[idx]
        r, c = linear_sum_assignment(mat)
        chosen = mat[r, c] < 1e9
        lut = {(int(x), int(y)): int(p) for x, y, p in zip(r_inv, c_inv, idx, strict=True)}
        for x, y in zip(r[chosen], c[chosen], strict=True):
            keep[lut[(int(x), int(y))]] = True
    return keep


def associate(
    table: DetectionTable, plan: PlanDetections, config: AssociationConfig | None = None
) -> FusedObservations:
    """Fuse the detections of all cameras into one observation per road user per slot.

    Args:
        table: detections of all cameras (:func:`~.detections.table_from_records`).
        plan: their plan positions (:func:`~.projection.project_detections`), row for row.
        config: gates and slot grid (defaults: :class:`AssociationConfig`).

    Returns:
        :class:`FusedObservations`; invalid detections belong to no cluster.
    """
    cfg = config or AssociationConfig()
    rate = cfg.rate_hz or infer_rate(table)
    gate_m = per_class(cfg.gate_m, default=2.5)
    slot_all = slot_of(table.t, rate, cfg.origin_s)
    member = np.full(len(table), -1, np.int64)
    valid = plan.valid.copy()
    # A camera faster than the slot rate contributes only its frame nearest the slot centre.
    dist = np.abs(table.t - (cfg.origin_s + slot_all / rate))
    for ci in range(len(table.cameras)):
        rows = np.nonzero(valid & (table.camera == ci))[0]
        if rows.size:
            best = np.full(int(slot_all[rows].max()) + 1, np.inf)
            np.minimum.at(best, slot_all[rows], dist[rows])
            valid[rows] &= np.isclose(dist[rows], best[slot_all[rows]])

    info_sum = np.zeros((0, 2, 2))
    vec_sum = np.zeros((0, 2))
    c_slot = np.zeros(0, np.int64)
    c_group = np.zeros(0, np.int64)
    c_cls = np.zeros(0, np.int64)
    inv_all, _ = _inv2(np.where(valid[:, None, None], plan.cov, np.eye(2)))
    for ci in range(len(table.cameras)):
        rows = np.nonzero(valid & (table.camera == ci))[0]
        if rows.size == 0:
            continue
        d_key = slot_all[rows] * 4 + CLASS_GROUP[table.cls[rows]]
        order = np.argsort(d_key, kind="stable")
        rows, d_key = rows[order], d_key[order]
        d_inv = inv_all[rows]
        matched = np.zeros(rows.size, dtype=bool)
        if c_slot.size:
            c_key = c_slot * 4 + c_group
            c_order = np.argsort(c_key, kind="stable")
            pi, pj = _pairs(c_key[c_order], d_key)
            pi = c_order[pi]
            all_cov, _ = _inv2(info_sum)
            all_mean = np.einsum("nij,nj->ni", all_cov, vec_sum)
            # Distance gate first (cheap), then Mahalanobis on the few pairs left.
            diff = plan.xy[rows[pj]] - all_mean[pi]
            d = np.hypot(diff[:, 0], diff[:, 1])
            near = d <= np.maximum(gate_m[c_cls[pi]], gate_m[table.cls[rows[pj]]])
            pi, pj, diff = pi[near], pj[near], diff[near]
            s_inv, s_det = _inv2(all_cov[pi] + plan.cov[rows[pj]])
            m2 = np.einsum("ni,nij,nj->n", diff, s_inv, diff)
            ok = m2 <= cfg.mahalanobis_gate
            # Cost: the Gaussian negative log-likelihood ``m2 + ln det S``, not ``m2`` alone. With
            # ``m2`` alone a vague detection (a box-bottom ground point of a half-hidden person, 0.3 m
            # sigma) is cheaper than a precise one of the right person 0.2 m away, and two people
            # standing together merge into one cluster while the right detection opens its own.
            cost = m2[ok] + np.log(np.maximum(s_det[ok], 1e-12))
            pi, pj = pi[ok], pj[ok]
            keep = _resolve(pi, pj, cost, c_slot.size, rows.size, d_key[pj])
            pi, pj = pi[keep], pj[keep]
            info_sum[pi] += d_inv[pj]
            vec_sum[pi] += np.einsum("nij,nj->ni", d_inv[pj], plan.xy[rows[pj]])
            member[rows[pj]] = pi
            matched[pj] = True
        new = np.nonzero(~matched)[0]
        member[rows[new]] = c_slot.size + np.arange(new.size)
        info_sum = np.concatenate([info_sum, d_inv[new]])
        vec_sum = np.concatenate([vec_sum, np.einsum("nij,nj->ni", d_inv[new], plan.xy[rows[new]])])
        c_slot = np.concatenate([c_slot, slot_all[rows[new]]])
        c_group = np.concatenate([c_group, CLASS_GROUP[table.cls[rows[new]]].astype(np.int64)])
        c_cls = np.concatenate([c_cls, table.cls[rows[new]]])
    return _finish(table, member, info_sum, vec_sum, c_slot, c_group, rate, cfg.origin_s)


def _finish(
    table: DetectionTable,
    member: IntArray,
    info_sum: FloatArray,
    vec_sum: FloatArray,
    c_slot: IntArray,
    c_group: IntArray,
    rate: float,
    origin: float,
) -> FusedObservations:
    n_c = c_slot.size
    order = np.argsort(c_slot, kind="stable")
    rank = np.empty(n_c, np.int64)
    rank[order] = np.arange(n_c)
    has = member >= 0
    member = np.where(has, rank[np.where(has, member, 0)], -1)
    cov, _ = _inv2(info_sum[order]) if n_c else (np.zeros((0, 2, 2)), None)
    xy = np.einsum("nij,nj->ni", cov, vec_sum[order]) if n_c else np.zeros((0, 2))
    m = member[has]
    count = np.bincount(m, minlength=n_c)
    t = np.bincount(m, weights=table.t[has], minlength=n_c) / np.maximum(count, 1)
    votes = np.zeros((n_c, len(CLASSES)))
    np.add.at(votes, (m, table.cls[has]), table.score[has] + 1e-6)
    miss = np.ones(n_c)
    np.multiply.at(miss, m, 1.0 - table.score[has])
    cams = np.zeros(n_c, np.int64)
    np.bitwise_or.at(cams, m, np.left_shift(1, table.camera[has]).astype(np.int64))
    return FusedObservations(
        slot=c_slot[order],
        t=t,
        xy=xy,
        cov=cov,
        cls=votes.argmax(axis=1).astype(np.int64),
        group=c_group[order],
        score=1.0 - miss,
        cameras=cams,
        n_members=count.astype(np.int64),
        member_cluster=member,
        rate_hz=rate,
        origin_s=origin,
    )
