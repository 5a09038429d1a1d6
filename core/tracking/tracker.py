"""Online multi-object tracking in the plan view, with association at the detection level.

A thin stateful :class:`Tracker` over the pure functions of :mod:`.kalman`. Per slot it predicts
every live track to the slot's time and matches the tracks to the slot's *measurements*: in the
pipeline these are the single-camera detections (:func:`track_detections`), so each camera's
detection is given to the track whose prediction explains it best, and one track takes at most
one detection per camera. The match is one globally optimal assignment (Hungarian) whose rows are
(track, camera) pairs, on the Gaussian negative log-likelihood ``d^2 + ln det S`` (``d^2`` the
squared Mahalanobis distance), gated by class group, by a chi-square bound and by a distance in
metres that grows while a track coasts. A track's matched detections are fused (information
weighted) into one update.

Why detections and not the across-camera clusters of :func:`~..fusion.associate.associate`:
clustering one slot on its own cannot tell a half-hidden person's vague ground point (seen by one
camera only) from a poor view of the neighbour 0.5 m away, and merges them; the track that lost
its person then takes the merged observation and the two identities swap. The tracks' predictions
know there are two people there. The clusters are still used where there is no track: detections
left unmatched start one tentative track per (remaining part of a) cluster, confirmed after
``min_hits`` hits; a tentative track that misses ``tentative_max_misses`` slots in a row is
dropped, a confirmed one ends after ``max_coast_s`` without an update. While it coasts a track
keeps predicting, so a road user who walks from one camera's view into another's, or behind a
parked bus, gets its identity back when it is seen again (gap bridging; longer gaps are bridged
afterwards by :func:`.stitch.link_tracklets`).

:func:`track_observations` runs the same tracker on fused observations (one measurement per
cluster, all from one "camera"), for callers that have no per-camera detections.

The coordinate transform is injected: ``Tracker(config, transform=...)`` maps incoming
measurements (positions and covariances) into the tracking frame; the default is the identity
(track in plan metres).

Speed: the per-slot loop is the pipeline's only Python loop over time, so everything that does
not depend on the tracks' state (information matrices, classes, groups, slot bounds) is computed
for all measurements before it, and inside it every step is one vectorised call over the slot.
"""

from __future__ import annotations

import itertools

import numpy as np
from scipy.optimize import linear_sum_assignment

from ..classes import CLASS_GROUP, CLASSES, HEIGHTS, PERSON, per_class
from ..fusion.associate import FusedObservations
from ..fusion.projection import at_class_height
from . import kalman, loop_jit
from .kalman import FloatArray
from .tracker_config import PointTransform, TrackAssignment, TrackerConfig, identity_transform

IntArray = np.ndarray

#: Row key of the assignment: ``track * _CAMERA_STRIDE + camera`` (cameras are < 64: bit masks).
_CAMERA_STRIDE = 64
_NO_MATCH = 1e6
#: Widening of the first (metre) gate for vehicle detections of another class than the track, m.
_RECLASS_SLACK_M = 4.0


def _grow(a: np.ndarray, need: int) -> np.ndarray:
    """``a`` with room for ``need`` rows (capacity doubles, so appends are amortised O(1))."""
    if need <= a.shape[0]:
        return a
    out = np.zeros((max(need, 2 * a.shape[0]), *a.shape[1:]), a.dtype)
    out[: a.shape[0]] = a
    return out


class Tracker:
    """Stateful tracker; feed it one slot at a time with :meth:`step`, then call :meth:`result`.

    Live tracks are rows of ``x`` (L, 4), ``P`` (L, 4, 4) and the per-track arrays; every track
    ever started also has a provisional id (its row in the ``_votes`` / ``_group`` / ``_confirmed``
    registers), which :meth:`step` returns for each measurement.
    """

    def __init__(self, config: TrackerConfig | None = None, transform: PointTransform | None = None) -> None:
        self.config = config or TrackerConfig()
        self.transform = transform or identity_transform
        cfg = self.config
        self._q = per_class(cfg.process_noise, default=1.0)
        self._v0 = per_class(cfg.speed_sigma, default=5.0)
        self._gate = per_class(cfg.gate_m, default=3.0)
        self._coast = per_class(cfg.max_coast_s, default=2.5)
        self._manoeuvre = per_class(cfg.manoeuvre_m, default=0.5) ** 2
        self.x = np.zeros((0, 4))
        self.P = np.zeros((0, 4, 4))
        self.t = np.zeros(0)
        self.last = np.zeros(0)
        self.ids = np.zeros(0, np.int64)
        self.group = np.zeros(0, np.int64)
        self.cls = np.zeros(0, np.int64)
        self.hits = np.zeros(0, np.int64)
        self.misses = np.zeros(0, np.int64)
        self.confirmed = np.zeros(0, bool)
        self._n_ids = 0
        self._votes = np.zeros((64, len(CLASSES)))
        self._group = np.zeros(64, np.int64)
        self._confirmed = np.zeros(64, bool)

    def step(
        self,
        t: FloatArray,
        xy: FloatArray,
        cov: FloatArray,
        cls: IntArray,
        camera: IntArray,
        score: FloatArray,
        birth: IntArray,
        origin: FloatArray | None = None,
    ) -> IntArray:
        """Process the ``k`` measurements of one slot; returns each one's provisional track id (k,).

        Args:
            t: (k,) capture times, s. xy: (k, 2) positions, m. cov: (k, 2, 2) covariances, m^2.
            cls: (k,) class indices. camera: (k,) camera index (< 64): a track takes at most one
                measurement per camera. score: (k,) detection scores (class vote weights).
            birth: (k,) cluster key: unmatched measurements with one key start one track.
            origin: (k, 3) centre of the camera that saw each measurement (plan metres), or None.
                With it, a vehicle detection whose class differs from a track's (a car called
                "truck") is compared with, and updates, that track at the track's class height
                (:func:`~..fusion.projection.at_class_height`), not 2-3 m along its camera ray.
        """
        xy, cov = self.transform(xy, cov)
        k = xy.shape[0]
        prov = np.full(k, -1, np.int64)
        if k == 0:
            self._end_slot(None)
            return prov
        t_s = float(t.mean())
        group = CLASS_GROUP[cls]
        self._expire(t_s)
        if self.x.shape[0]:
            self._predict(t_s)
            ii, jj, zp, rp = self._match(t_s, xy, cov, cls, group, camera, origin)
            if ii.size:
                self._update(ii, jj, zp, rp, cls, score, t_s)
                prov[jj] = self.ids[ii]
        free = prov < 0
        if free.any():
            prov[free] = self._births(np.nonzero(free)[0], t, xy, cov, cls, group, score, birth)
        self._end_slot(t_s)
        return prov

    def _expire(self, t_s: float) -> None:
        """End the confirmed tracks past their coasting budget (s) at the slot time ``t_s`` (s), before matching."""
        if self.x.shape[0]:
            expired = self.confirmed & (t_s - self.last > self._coast[self.cls])
            if expired.any():
                self._retire(expired)

    def _predict(self, t_s: float) -> None:
        """Move every live track to the slot time ``t_s`` (s).

        A track that is not updated keeps the prediction (composing constant-velocity predictions is
        exact), so there is no per-track clock.
        """
        self.x, self.P = kalman.predict(self.x, self.P, np.maximum(t_s - self.t, 0.0), self._q[self.cls])
        self.t[:] = t_s

    def _match(
        self,
        t_s: float,
        xy: FloatArray,
        cov: FloatArray,
        cls: IntArray,
        group: IntArray,
        camera: IntArray,
        origin: FloatArray | None,
    ) -> tuple[IntArray, IntArray, FloatArray, FloatArray]:
        """Pairs of a live track and a measurement of the slot (arguments as in :meth:`step`, ``group`` (k,) the
        measurements' class groups): gated, then assigned at most one per track and camera.

        Returns:
            ``(ii, jj, zp, rp)``: track rows (m,) sorted, measurement indices (m,), and each pair's
            measurement (m, 2) in metres and covariance (m, 2, 2) in m², at the track's class height.
        """
        ii, jj, zp, rp, ex, ey = self._gate_pairs(t_s, xy, cov, cls, group, origin)
        if not ii.size:
            return ii, jj, zp, rp
        ii, jj, zp, rp, value = self._mahalanobis(ii, jj, zp, rp, ex, ey)
        if not ii.size:
            return ii, jj, zp, rp
        pick = self._assign(ii, jj, value, camera)
        return ii[pick], jj[pick], zp[pick], rp[pick]

    def _gate_pairs(
        self,
        t_s: float,
        xy: FloatArray,
        cov: FloatArray,
        cls: IntArray,
        group: IntArray,
        origin: FloatArray | None,
    ) -> tuple[IntArray, IntArray, FloatArray, FloatArray, FloatArray, FloatArray]:
        """Candidate pairs within the distance gate (metres, growing with the coast) and of one class group.

        Distance and class gates first (cheap, on all pairs); Mahalanobis is left to :meth:`_mahalanobis`. A
        detection of another vehicle class may move by up to ``_RECLASS_SLACK_M`` when put at the track's
        class height: a wider first gate, the exact one after the move.

        Returns:
            ``(ii, jj, zp, rp, ex, ey)``: track rows (m,), measurement indices (m,), the pairs' measurements
            (m, 2) m and covariances (m, 2, 2) m², and the innovations along x and y (m,) m.
        """
        dx = xy[None, :, 0] - self.x[:, None, 0]
        dy = xy[None, :, 1] - self.x[:, None, 1]
        coast = t_s - self.last
        gate = self._gate[self.cls] + self.config.gate_growth_mps * np.maximum(coast, 0.0)
        reclass = origin is not None and bool(np.any((cls != PERSON) & np.isfinite(origin[:, 2])))
        wide = gate + (_RECLASS_SLACK_M * (self.cls != PERSON) if reclass else 0.0)
        near = (dx * dx + dy * dy <= (wide * wide)[:, None]) & (self.group[:, None] == group[None, :])
        ii, jj = np.nonzero(near)
        zp, rp = xy[jj], cov[jj]
        if ii.size and reclass and origin is not None:
            zp, rp = at_class_height(zp, rp, origin[jj], cls[jj], self.cls[ii])
            ex, ey = zp[:, 0] - self.x[ii, 0], zp[:, 1] - self.x[ii, 1]
            ok = ex * ex + ey * ey <= gate[ii] ** 2
            return ii[ok], jj[ok], zp[ok], rp[ok], ex[ok], ey[ok]
        return ii, jj, zp, rp, dx[ii, jj], dy[ii, jj]

    def _mahalanobis(
        self, ii: IntArray, jj: IntArray, zp: FloatArray, rp: FloatArray, ex: FloatArray, ey: FloatArray
    ) -> tuple[IntArray, IntArray, FloatArray, FloatArray, FloatArray]:
        """The candidate pairs (as returned by :meth:`_gate_pairs`) within the Mahalanobis gate, and each one's
        cost (m,): squared Mahalanobis distance + log det of the innovation covariance (m²), plus the penalty
        of a tentative track."""
        cfg = self.config
        man = self._manoeuvre[self.cls[ii]]
        a = self.P[ii, 0, 0] + rp[:, 0, 0] + man
        b = self.P[ii, 0, 1] + rp[:, 0, 1]
        d = self.P[ii, 1, 1] + rp[:, 1, 1] + man
        det = a * d - b * b
        m2 = (d * ex * ex - 2.0 * b * ex * ey + a * ey * ey) / det
        ok = m2 <= cfg.mahalanobis_gate
        ii, jj, zp, rp = ii[ok], jj[ok], zp[ok], rp[ok]
        value = m2[ok] + np.log(np.maximum(det[ok], 1e-12))
        value += np.where(self.confirmed[ii], 0.0, cfg.tentative_penalty)
        return ii, jj, zp, rp, value

    @staticmethod
    def _assign(ii: IntArray, jj: IntArray, value: FloatArray, camera: IntArray) -> IntArray:
        """Optimal pairs from gated candidates ``(track ii, measurement jj)`` with costs ``value``:
        the indices of the chosen candidates, sorted by track."""
        row_key = ii * _CAMERA_STRIDE + camera[jj]
        # A candidate that is alone in its row and in its column needs no solver (most are).
        r_id, r_inv, r_cnt = np.unique(row_key, return_inverse=True, return_counts=True)
        c_cnt = np.bincount(jj)
        if r_cnt.max() == 1 and c_cnt.max() == 1:
            out: IntArray = np.argsort(ii, kind="stable")
            return out
        c_id, c_inv = np.unique(jj, return_inverse=True)
        cost = np.full((r_id.size, c_id.size), _NO_MATCH)
        cand = np.full((r_id.size, c_id.size), -1, np.int64)
        cost[r_inv, c_inv] = value
        cand[r_inv, c_inv] = np.arange(ii.size)
        r, c = linear_sum_assignment(cost)
        good = cost[r, c] < _NO_MATCH
        # ``r`` is in row-key order, i.e. by track.
        chosen: IntArray = cand[r[good], c[good]]
        return chosen

    def _update(
        self,
        ii: IntArray,
        jj: IntArray,
        xy: FloatArray,
        cov: FloatArray,
        cls: IntArray,
        score: FloatArray,
        t_s: float,
    ) -> None:
        """Kalman update of the tracks ``ii`` (sorted) with their measurements ``jj``, fused per track;
        ``xy`` (m, 2) and ``cov`` (m, 2, 2) are the pairs' measurements (at the track's class)."""
        # ``ii`` comes sorted from :meth:`_assign`: its distinct values without a sort.
        head = np.r_[True, ii[1:] != ii[:-1]]
        rows = ii[head]
        if rows.size == ii.size:
            z, r = xy, cov
        else:
            # Several cameras' detections of one track: one information-weighted measurement.
            inv = np.cumsum(head) - 1
            w = kalman.inv2(cov)
            wz = np.einsum("nij,nj->ni", w, xy)
            info = np.zeros((rows.size, 2, 2))
            vec = np.zeros((rows.size, 2))
            np.add.at(info, inv, w)
            np.add.at(vec, inv, wz)
            r = kalman.inv2(info)
            z = np.einsum("nij,nj->ni", r, vec)
        self.x[rows], self.P[rows], _ = kalman.update(self.x[rows], self.P[rows], z, r)
        self.last[rows] = t_s
        self.hits[rows] += 1
        self.misses[rows] = -1  # reset to 0 by _end_slot's increment
        np.add.at(self._votes, (self.ids[ii], cls[jj]), score[jj])

    def _births(
        self,
        free: IntArray,
        t: FloatArray,
        xy: FloatArray,
        cov: FloatArray,
        cls: IntArray,
        group: IntArray,
        score: FloatArray,
        birth: IntArray,
    ) -> IntArray:
        """Start one tentative track per birth key among the measurements ``free``; their ids."""
        keys, inv = np.unique(birth[free], return_inverse=True)
        m = keys.size
        if m == free.size:
            z, r = xy[free], cov[free]
        else:
            w = kalman.inv2(cov[free])
            info = np.zeros((m, 2, 2))
            vec = np.zeros((m, 2))
            np.add.at(info, inv, w)
            np.add.at(vec, inv, np.einsum("nij,nj->ni", w, xy[free]))
            r = kalman.inv2(info)
            z = np.einsum("nij,nj->ni", r, vec)
        first = np.zeros(m, np.int64)
        first[inv[::-1]] = free[::-1]  # the first measurement of each key gives its group
        ids = np.arange(self._n_ids, self._n_ids + m)
        self._n_ids += m
        self._votes = _grow(self._votes, self._n_ids)
        self._group = _grow(self._group, self._n_ids)
        self._confirmed = _grow(self._confirmed, self._n_ids)
        np.add.at(self._votes, (ids[inv], cls[free]), score[free])
        self._group[ids] = group[first]
        new_cls = self._votes[ids].argmax(axis=1)
        x0, p0 = kalman.initial_state(z, r, self._v0[new_cls])
        t0 = t[first]
        self.x = np.concatenate([self.x, x0])
        self.P = np.concatenate([self.P, p0])
        self.t = np.concatenate([self.t, t0])
        self.last = np.concatenate([self.last, t0])
        self.ids = np.concatenate([self.ids, ids])
        self.group = np.concatenate([self.group, group[first]])
        self.cls = np.concatenate([self.cls, new_cls])
        self.hits = np.concatenate([self.hits, np.ones(m, np.int64)])
        self.misses = np.concatenate([self.misses, np.full(m, -1, np.int64)])
        self.confirmed = np.concatenate([self.confirmed, np.zeros(m, bool)])
        out: IntArray = ids[inv]
        return out

    def _end_slot(self, t_s: float | None) -> None:
        """Count misses, confirm, refresh classes and drop dead tracks at the end of a slot."""
        if self.x.shape[0] == 0:
            return
        cfg = self.config
        self.misses += 1
        promote = ~self.confirmed & (self.hits >= cfg.min_hits)
        if promote.any():
            self._confirmed[self.ids[promote]] = True
            self.confirmed |= promote
        self.cls = self._votes[self.ids].argmax(axis=1)
        drop = ~self.confirmed & (self.misses > cfg.tentative_max_misses)
        if t_s is not None:
            drop |= self.confirmed & (t_s - self.last > self._coast[self.cls])
        if drop.any():
            self._retire(drop)

    def _retire(self, drop: np.ndarray) -> None:
        keep = ~drop
        for name in ("x", "P", "t", "last", "ids", "group", "cls", "hits", "misses", "confirmed"):
            setattr(self, name, getattr(self, name)[keep])

    def result(self, prov: IntArray) -> tuple[IntArray, IntArray, IntArray]:
        """Confirmed tracks numbered 0..T-1 in order of birth: ``(track of each provisional id in
        prov (same shape), track_class (T,), track_group (T,))``."""
        n = self._n_ids
        confirmed = self._confirmed[:n]
        lut = np.full(n + 1, -1, np.int64)
        lut[:-1][confirmed] = np.arange(int(confirmed.sum()))
        out: IntArray = lut[np.where(prov >= 0, prov, n)]
        return (
            out,
            self._votes[:n][confirmed].argmax(axis=1).astype(np.int64),
            self._group[:n][confirmed].astype(np.int64),
        )


def _run(
    tracker: Tracker,
    slot: IntArray,
    t: FloatArray,
    xy: FloatArray,
    cov: FloatArray,
    cls: IntArray,
    camera: IntArray,
    score: FloatArray,
    birth: IntArray,
    origin: FloatArray | None = None,
    jit: bool | None = None,
) -> IntArray:
    """Feed measurements sorted by slot to ``tracker``, one slot per step; provisional ids (M,).

    ``jit``: run all slots in the compiled loop of :mod:`.loop_jit` (same result); None = when
    numba is there and the tracker has no custom transform (the compiled loop tracks in the
    measurements' own frame). False: the numpy :meth:`Tracker.step` per slot (the reference).
    """
    prov = np.full(slot.size, -1, np.int64)
    if slot.size == 0:
        return prov
    if jit is None:
        jit = loop_jit.AVAILABLE and tracker.transform is identity_transform
    if jit and tracker.transform is not identity_transform:
        raise ValueError("the compiled tracker loop supports the identity transform only")
    cls = cls.astype(np.int64)
    if jit:
        return _run_compiled(tracker, slot, t, xy, cov, cls, camera, score, birth, origin)
    bounds = np.r_[0, np.nonzero(np.diff(slot))[0] + 1, slot.size].tolist()
    for a, b in itertools.pairwise(bounds):
        prov[a:b] = tracker.step(
            t[a:b],
            xy[a:b],
            cov[a:b],
            cls[a:b],
            camera[a:b],
            score[a:b],
            birth[a:b],
            None if origin is None else origin[a:b],
        )
    return prov


def _run_compiled(
    tracker: Tracker,
    slot: IntArray,
    t: FloatArray,
    xy: FloatArray,
    cov: FloatArray,
    cls: IntArray,
    camera: IntArray,
    score: FloatArray,
    birth: IntArray,
    origin: FloatArray | None,
) -> IntArray:
    """:func:`_run` through :func:`.loop_jit.run_slots`; leaves ``tracker``'s id registers as the
    per-slot loop would (so :meth:`Tracker.result` applies), not its live tracks."""
    if np.any(np.diff(slot) < 0) or np.any((np.diff(slot) == 0) & (np.diff(birth) < 0)):
        raise ValueError("measurements must be sorted by slot, and by birth key within a slot")
    cfg = tracker.config
    bounds = np.r_[0, np.nonzero(np.diff(slot))[0] + 1, slot.size].astype(np.int64)
    f64 = np.float64
    prov, votes, group, confirmed, n_ids = loop_jit.run_slots(
        bounds,
        np.ascontiguousarray(t, f64),
        np.ascontiguousarray(xy, f64),
        np.ascontiguousarray(cov, f64),
        cls,
        CLASS_GROUP[cls].astype(np.int64),
        np.ascontiguousarray(camera, np.int64),
        np.ascontiguousarray(score, f64),
        np.ascontiguousarray(birth, np.int64),
        np.zeros((1, 3)) if origin is None else np.ascontiguousarray(origin, f64),
        origin is not None,
        tracker._q,
        tracker._v0,
        tracker._gate,
        tracker._coast,
        tracker._manoeuvre,
        HEIGHTS / 2.0,
        PERSON,
        len(CLASSES),
        float(cfg.gate_growth_mps),
        float(cfg.mahalanobis_gate),
        int(cfg.min_hits),
        int(cfg.tentative_max_misses),
        float(cfg.tentative_penalty),
        _RECLASS_SLACK_M,
        _NO_MATCH,
    )
    tracker._votes, tracker._group, tracker._confirmed, tracker._n_ids = votes, group, confirmed, int(n_ids)
    out: IntArray = prov
    return out


def track_detections(
    fused: FusedObservations,
    t: FloatArray,
    xy: FloatArray,
    cov: FloatArray,
    camera: IntArray,
    cls: IntArray,
    score: FloatArray,
    config: TrackerConfig | None = None,
    transform: PointTransform | None = None,
    origin: FloatArray | None = None,
    *,
    jit: bool | None = None,
) -> TrackAssignment:
    """Track the single-camera detections that :func:`~..fusion.associate.associate` used.

    Args:
        fused: the association of the same detections (its slots, and its clusters as births).
        t: (N,) capture times, s. xy: (N, 2) plan positions, m. cov: (N, 2, 2), m^2 (invalid
            rows may be NaN: only rows with ``fused.member_cluster >= 0`` are read).
        camera: (N,) camera index. cls: (N,) class index. score: (N,) detection score.
        origin: (N, 3) centre of each row's camera (:func:`~..fusion.projection.camera_origins`),
            or None: vehicle detections are then compared at their own class height only. Only
            meaningful without a ``transform`` (positions in plan metres).
        jit: use the compiled slot loop (see :func:`_run`; None = when available).

    Returns:
        :class:`TrackAssignment` with ``detection_track`` (N,) and ``cluster_track`` (C,).
    """
    tracker = Tracker(config, transform)
    mc = fused.member_cluster
    rows = np.nonzero(mc >= 0)[0]
    rows = rows[np.argsort(mc[rows], kind="stable")]  # clusters are sorted by slot
    birth = mc[rows]
    prov = _run(
        tracker,
        fused.slot[birth],
        t[rows],
        xy[rows],
        cov[rows],
        cls[rows],
        camera[rows],
        score[rows],
        birth,
        None if origin is None else origin[rows],
        jit,
    )
    tr_rows, track_class, track_group = tracker.result(prov)
    det = np.full(mc.size, -1, np.int64)
    det[rows] = tr_rows
    # A cluster's track: the one that took most of its detections.
    cluster_track = np.full(len(fused), -1, np.int64)
    got = tr_rows >= 0
    if got.any():
        n_t = int(track_class.size)
        key = birth[got] * (n_t + 1) + tr_rows[got]
        uk, cnt = np.unique(key, return_counts=True)
        order = np.lexsort((cnt, uk // (n_t + 1)))
        uk = uk[order]
        cl = uk // (n_t + 1)
        last = np.r_[cl[1:] != cl[:-1], True]
        cluster_track[cl[last]] = uk[last] % (n_t + 1)
    return TrackAssignment(cluster_track, track_class, track_group, det)


def track_observations(
    fused: FusedObservations,
    config: TrackerConfig | None = None,
    transform: PointTransform | None = None,
    *,
    jit: bool | None = None,
) -> TrackAssignment:
    """Run a :class:`Tracker` over the fused observations of ``fused`` (sorted by slot), one
    measurement per cluster (``detection_track`` is None); ``jit`` as in :func:`_run`."""
    tracker = Tracker(config, transform)
    n = len(fused)
    prov = _run(
        tracker,
        fused.slot,
        fused.t,
        fused.xy,
        fused.cov,
        fused.cls,
        np.zeros(n, np.int64),
        fused.score,
        np.arange(n),
        jit=jit,
    )
    cluster_track, track_class, track_group = tracker.result(prov)
    return TrackAssignment(cluster_track, track_class, track_group)
