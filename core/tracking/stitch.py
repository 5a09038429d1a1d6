"""Joining track pieces: across gaps within a run, and across chunks of a long recording.

* :func:`link_tracklets` bridges gaps longer than the tracker's coasting budget (a pedestrian
  hidden behind a bus for five seconds): a track that ends is joined to one that starts a
  little later where the first one's constant-velocity extrapolation says it should be
  (Hungarian on the Mahalanobis distance, gated by time, distance, class group and the
  acceleration the join would need: a car leaving northwards is not the car that appears
  standing or reversing in the next lane a few seconds later).
* :func:`chunk_bounds` and :func:`stitch_chunks`: a long recording is cut into chunks that
  overlap by ``overlap_s``; each chunk is fused and tracked on its own (one Celery task each,
  in parallel), and tracks of consecutive chunks that run together through the overlap are
  given one id. The seam is the middle of the overlap, where both chunks have seen
  ``overlap_s / 2`` of context on either side.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt
import pandas as pd
from scipy.optimize import linear_sum_assignment

from ..classes import CLASS_GROUP, CLASS_INDEX, per_class
from ..fusion.associate import _inv2
from . import kalman
from .heading import HeadingConfig, smooth_headings
from .kalman import FloatArray
from .kinematics import kinematics
from .smooth import IntArray, Smoothed, track_ends
from .trajectories import TRAJECTORY_COLUMNS, file_columns


@dataclass(frozen=True)
class LinkConfig:
    """Settings of :func:`link_tracklets`.

    Attributes:
        max_gap_s: longest gap bridged, seconds.
        gate_m: base distance gate per class, metres; grows by ``growth_mps`` per second of gap.
        growth_mps: growth of the distance gate per second of gap, m/s, per class.
        mahalanobis_gate: largest squared Mahalanobis distance (chi-square, 2 dof).
        max_accel_mps2: largest acceleration of the bridge across the gap, per class, m/s^2 (see
            :func:`bridge_acceleration`): a motor vehicle's hard braking is 6-8 m/s^2 and it never
            reverses at speed, a pedestrian turns round within a second or two.
        velocity_noise_mps: 1-sigma error of a tracklet's velocity at its ends, m/s; the acceleration
            limit is widened by ``6 x`` this ``/ gap`` (what two such errors do to the bridge), so
            short gaps are gated by position alone.
        accel_min_gap_s: the acceleration gate applies to gaps at least this long: across a shorter one
            a few decimetres of position noise at the ends read as tens of m/s^2 (a 0.1 s gap bridged
            across 0.4 m of noise "needs" 240 m/s^2), and the position gates decide alone.
        reverse_deg: a vehicle (any class but person) moving at ``moving_mps`` or more at both ends
            whose directions differ by more than this is not one vehicle: it would have turned round
            within the gap, which a U-turn cannot do where the straight-line prediction puts it.
        moving_mps: see ``reverse_deg``.
    """

    max_gap_s: float = 6.0
    gate_m: dict[str, float] = field(
        default_factory=lambda: {"person": 1.0, "bicycle": 2.0, "motorcycle": 2.5, "car": 2.5, "bus": 3.5, "truck": 3.5}
    )
    growth_mps: dict[str, float] = field(
        default_factory=lambda: {"person": 0.6, "bicycle": 1.5, "motorcycle": 2.5, "car": 2.5, "bus": 2.0, "truck": 2.0}
    )
    mahalanobis_gate: float = 16.0
    max_accel_mps2: dict[str, float] | None = field(
        default_factory=lambda: {"person": 3.0, "bicycle": 4.0, "motorcycle": 7.0, "car": 7.0, "bus": 6.0, "truck": 6.0}
    )
    velocity_noise_mps: float = 1.0
    accel_min_gap_s: float = 1.0
    reverse_deg: float | None = 120.0
    moving_mps: float = 1.5


def bridge_acceleration(state_a: FloatArray, state_b: FloatArray, gap_s: FloatArray) -> FloatArray:
    """Peak acceleration (m/s^2) of the smoothest motion that joins two tracklets across a gap.

    The bridge is the cubic (Hermite) curve from the end state of ``a`` to the start state of ``b``
    (positions and velocities both met); its acceleration is linear in time, so its peak is at one of
    the ends: ``(6 dp - (4 va + 2 vb) g) / g^2`` and ``(-6 dp + (2 va + 4 vb) g) / g^2``. A car leaving
    at 8 m/s that "reappears" 45 m on, 5 s later, moving back at 2 m/s needs 9 m/s^2.

    Args:
        state_a, state_b: (n, 4) states ``x, y, vx, vy`` (m, m/s) at the end of ``a`` / start of ``b``.
        gap_s: (n,) time between them, seconds (> 0).
    """
    g = np.asarray(gap_s, np.float64)[:, None]
    dp = state_b[:, :2] - state_a[:, :2]
    va, vb = state_a[:, 2:4], state_b[:, 2:4]
    acc_a = (6.0 * dp - (4.0 * va + 2.0 * vb) * g) / g**2
    acc_b = (-6.0 * dp + (2.0 * va + 4.0 * vb) * g) / g**2
    peak: FloatArray = np.maximum(np.hypot(acc_a[:, 0], acc_a[:, 1]), np.hypot(acc_b[:, 0], acc_b[:, 1]))
    return peak


def _reverses(va: FloatArray, vb: FloatArray, cls: IntArray, cfg: LinkConfig) -> npt.NDArray[np.bool_]:
    """(n,) True where a non-person moves at both ends and its direction turned by more than ``reverse_deg``."""
    speed_a, speed_b = np.hypot(va[:, 0], va[:, 1]), np.hypot(vb[:, 0], vb[:, 1])
    moving = (speed_a >= cfg.moving_mps) & (speed_b >= cfg.moving_mps) & (cls != CLASS_INDEX["person"])
    cos = np.einsum("ni,ni->n", va, vb) / np.maximum(speed_a * speed_b, 1e-9)
    limit = np.cos(np.radians(cfg.reverse_deg if cfg.reverse_deg is not None else 180.0))
    out: npt.NDArray[np.bool_] = moving & (cos < limit)
    return out


def link_tracklets(ends: TrackEnds, track_class: IntArray, q: FloatArray, config: LinkConfig | None = None) -> IntArray:
    """New track id for each of the T tracks; linked tracks share one id.

    Args:
        ends: first/last time, state and covariance of each track (:func:`track_ends_of`).
        track_class: (T,) class index of each track.
        q: (T,) process-noise spectral density of each track, m^2/s^3.
        config: gates (defaults: :class:`LinkConfig`).

    Returns:
        (T,) int64 ids 0..T'-1, numbered by first appearance; tracks without measurements keep
        a fresh id of their own.
    """
    cfg = config or LinkConfig()
    n = ends.t_start.shape[0]
    has = np.isfinite(ends.t_start)
    succ = np.full(n, -1, np.int64)
    idx = np.nonzero(has)[0]
    if idx.size > 1:
        t_end, t_start = ends.t_end[idx], ends.t_start[idx]
        gap = t_start[None, :] - t_end[:, None]
        group = CLASS_GROUP[track_class[idx]]
        cand = (gap > 0) & (gap <= cfg.max_gap_s) & (group[:, None] == group[None, :])
        a, b = np.nonzero(cand)
        if a.size:
            g = gap[a, b]
            x_pred, p_pred = kalman.predict(ends.x_end[idx[a]], ends.P_end[idx[a]], g, q[idx[a]])
            diff = ends.x_start[idx[b], :2] - x_pred[:, :2]
            s_inv, _ = _inv2(p_pred[:, :2, :2] + ends.P_start[idx[b], :2, :2])
            m2 = np.einsum("ni,nij,nj->n", diff, s_inv, diff)
            dist = np.hypot(diff[:, 0], diff[:, 1])
            cls_a = track_class[idx[a]]
            limit = per_class(cfg.gate_m, default=2.0)[cls_a] + per_class(cfg.growth_mps, default=1.5)[cls_a] * g
            ok = (m2 <= cfg.mahalanobis_gate) & (dist <= limit)
            if cfg.max_accel_mps2 is not None:
                accel = bridge_acceleration(ends.x_end[idx[a]], ends.x_start[idx[b]], g)
                accel_limit = per_class(cfg.max_accel_mps2, default=7.0)[cls_a] + 6.0 * cfg.velocity_noise_mps / g
                ok &= (accel <= accel_limit) | (g < cfg.accel_min_gap_s)
            if cfg.reverse_deg is not None:
                ok &= ~_reverses(ends.x_end[idx[a], 2:4], ends.x_start[idx[b], 2:4], cls_a, cfg)
            a, b, m2 = a[ok], b[ok], m2[ok]
            if a.size:
                ra, ia = np.unique(a, return_inverse=True)
                rb, ib = np.unique(b, return_inverse=True)
                cost = np.full((ra.size, rb.size), 1e9)
                cost[ia, ib] = m2
                r, c = linear_sum_assignment(cost)
                keep = cost[r, c] < 1e9
                succ[idx[ra[r[keep]]]] = idx[rb[c[keep]]]
    pred = np.full(n, -1, np.int64)
    pred[succ[succ >= 0]] = np.nonzero(succ >= 0)[0]
    root = np.arange(n)
    for i in range(n):
        if pred[i] < 0:
            j = i
            while succ[j] >= 0:
                root[succ[j]] = i
                j = succ[j]
    t0 = np.where(has, ends.t_start, np.inf)
    roots = np.unique(root)
    order = roots[np.argsort(t0[roots], kind="stable")]
    lut = np.empty(n, np.int64)
    lut[order] = np.arange(order.size)
    out: IntArray = lut[root]
    return out


@dataclass(frozen=True, eq=False)
class TrackEnds:
    """Both ends of T tracks: times (T,) s, states (T, 4), covariances (T, 4, 4); NaN if empty."""

    t_start: FloatArray
    x_start: FloatArray
    P_start: FloatArray
    t_end: FloatArray
    x_end: FloatArray
    P_end: FloatArray


def track_ends_of(sm: Smoothed, q: FloatArray, speed_sigma: FloatArray) -> TrackEnds:
    """:class:`TrackEnds` of smoothed tracks (covariances from :func:`.smooth.track_ends`)."""
    p_end, p_start, x_end, x_start = track_ends(sm, q, speed_sigma)
    counts = np.diff(sm.starts)
    has = counts > 0
    t_start = np.full(counts.size, np.nan)
    t_end = np.full(counts.size, np.nan)
    t_start[has] = sm.t[sm.starts[:-1][has]]
    t_end[has] = sm.t[sm.starts[1:][has] - 1]
    return TrackEnds(t_start, x_start, p_start, t_end, x_end, p_end)


def chunk_bounds(t_start: float, t_end: float, chunk_s: float, overlap_s: float) -> list[tuple[float, float]]:
    """``[(t0, t1), ...]`` chunks of ``chunk_s`` seconds covering ``[t_start, t_end]``, each
    extended by ``overlap_s`` into the next (the last one is not extended)."""
    if chunk_s <= 0 or overlap_s < 0:
        raise ValueError("chunk_s must be positive and overlap_s non-negative")
    out: list[tuple[float, float]] = []
    t = t_start
    while t < t_end or not out:
        out.append((t, min(t + chunk_s + overlap_s, t_end)))
        t += chunk_s
    return out


@dataclass(frozen=True)
class StitchConfig:
    """Settings of :func:`stitch_chunks`.

    Attributes:
        max_mean_distance_m: largest mean distance over the overlap between two pieces of one
            track, per class group (pedestrians, two-wheelers, motor vehicles).
        min_common_steps: fewest common time steps in the overlap to link two pieces.
    """

    max_mean_distance_m: tuple[float, float, float] = (0.6, 1.0, 1.5)
    min_common_steps: int = 5


def stitch_chunks(
    chunks: Sequence[pd.DataFrame],
    bounds: Sequence[tuple[float, float]],
    config: StitchConfig | None = None,
    cameras: Sequence[dict[int, set[str]]] | None = None,
    heading: HeadingConfig | None = None,
) -> tuple[pd.DataFrame, dict[int, set[str]]]:
    """Join the Trajectories DataFrames of consecutive overlapping chunks.

    Args:
        chunks: per chunk, its trajectories (track ids local to the chunk), on one common slot grid.
        bounds: per chunk, its ``(t0, t1)`` from :func:`chunk_bounds`.
        config: matching settings.
        cameras: per chunk, track id -> camera names that saw it (merged for joined tracks).

    Returns:
        ``(trajectories, cameras)`` with global track ids 0.., kinematics recomputed across seams.
    """
    cfg = config or StitchConfig()
    if len(chunks) != len(bounds):
        raise ValueError("need one (t0, t1) per chunk")
    out_parts: list[pd.DataFrame] = []
    out_cams: dict[int, set[str]] = {}
    prev: pd.DataFrame | None = None
    next_id = 0
    for k, df in enumerate(chunks):
        df = df.copy()
        local_ids = sorted(df["track_id"].unique().tolist())
        mapping: dict[int, int] = {}
        if prev is not None and len(prev) and len(df):
            seam_t, overlap_end = bounds[k][0], bounds[k - 1][1]
            mapping = _seam_matches(prev, df, seam_t, overlap_end, cfg)
            if mapping:
                out_parts[-1], df = _cut_at_seam(out_parts[-1], prev, df, mapping, (seam_t + overlap_end) / 2.0)
        next_id = _number_new_tracks(local_ids, mapping, next_id)
        _merge_cameras(out_cams, mapping, cameras[k] if cameras is not None else {})
        df["track_id"] = df["track_id"].map(mapping).astype(np.int64)
        out_parts.append(df)
        prev = df
    if not out_parts:
        return pd.DataFrame(columns=list(TRAJECTORY_COLUMNS)), out_cams
    return _joined_trajectories(out_parts, heading), out_cams


def _seam_matches(
    prev: pd.DataFrame, df: pd.DataFrame, seam_t: float, overlap_end: float, cfg: StitchConfig
) -> dict[int, int]:
    """Which tracks of a chunk continue tracks of the previous one: local id in ``df`` -> global id in ``prev``.

    Pairs of the same class group are compared over the overlap ``[seam_t, overlap_end]`` (seconds) at their
    common frames; those with at least ``cfg.min_common_steps`` of them and a mean distance (metres) within
    the group's limit are assigned one to one (Hungarian on the mean distance).
    """
    a_win = prev[(prev["t"] >= seam_t) & (prev["t"] <= overlap_end)]
    b_win = df[(df["t"] >= seam_t) & (df["t"] <= overlap_end)]
    merged = a_win.merge(b_win, on="frame", suffixes=("_a", "_b"))
    mapping: dict[int, int] = {}
    if not len(merged):
        return mapping
    ga = CLASS_GROUP[merged["class_a"].map(CLASS_INDEX).to_numpy()]
    gb = CLASS_GROUP[merged["class_b"].map(CLASS_INDEX).to_numpy()]
    merged = merged[ga == gb].assign(
        d=np.hypot(merged["x_a"] - merged["x_b"], merged["y_a"] - merged["y_b"])[ga == gb],
        g=ga[ga == gb],
    )
    pairs = merged.groupby(["track_id_a", "track_id_b"])
    stats = pairs.agg(d=("d", "mean"), n=("d", "size"), g=("g", "first"))
    limit = np.array(cfg.max_mean_distance_m)[stats["g"].to_numpy()]
    stats = stats[(stats["n"] >= cfg.min_common_steps) & (stats["d"].to_numpy() <= limit)]
    if not len(stats):
        return mapping
    ia = stats.index.get_level_values(0).to_numpy()
    ib = stats.index.get_level_values(1).to_numpy()
    ra, xa = np.unique(ia, return_inverse=True)
    rb, xb = np.unique(ib, return_inverse=True)
    cost = np.full((ra.size, rb.size), 1e9)
    cost[xa, xb] = stats["d"].to_numpy()
    r, c = linear_sum_assignment(cost)
    for i, j in zip(r, c, strict=True):
        if cost[i, j] < 1e9:
            mapping[int(rb[j])] = int(ra[i])
    return mapping


def _cut_at_seam(
    last_part: pd.DataFrame, prev: pd.DataFrame, df: pd.DataFrame, mapping: dict[int, int], cut: float
) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Joined tracks: the earlier piece up to the ``cut`` (seconds), the later piece from it.

    Returns ``(last_part, df)``: the previous chunk's output without the joined tracks' rows at or after the
    cut (``prev`` is that output, its ids global), and this chunk's rows without the rows before it.
    """
    a_ids = set(mapping.values())
    drop_prev = prev["track_id"].isin(a_ids) & (prev["t"] >= cut)
    last_part = last_part[~drop_prev.reindex(last_part.index, fill_value=False)]
    df = df[~(df["track_id"].isin(list(mapping)) & (df["t"] < cut))]
    return last_part, df


def _number_new_tracks(local_ids: list[int], mapping: dict[int, int], next_id: int) -> int:
    """Give each local id not in ``mapping`` the next global id (in place); returns the next id free."""
    for lid in local_ids:
        if lid not in mapping:
            mapping[lid] = next_id
            next_id += 1
    return next_id


def _merge_cameras(out_cams: dict[int, set[str]], mapping: dict[int, int], cams_k: dict[int, set[str]]) -> None:
    """Add the cameras of each local track (``cams_k``: local id -> names) to its global id's (in place)."""
    for lid, gid in mapping.items():
        out_cams.setdefault(gid, set()).update(cams_k.get(lid, set()))


def _joined_trajectories(out_parts: list[pd.DataFrame], heading: HeadingConfig | None) -> pd.DataFrame:
    """The chunks' parts, global ids, as one Trajectories DataFrame: one row per (track, frame), one class
    per track (its most frequent), speed (m/s), acceleration (m/s²) and heading (degrees) recomputed."""
    all_df = pd.concat(out_parts, ignore_index=True).sort_values(["track_id", "t"], kind="stable")
    all_df = all_df.drop_duplicates(["track_id", "frame"], keep="first").reset_index(drop=True)
    # One class per joined track (by rows), and kinematics recomputed across the seams.
    cls = all_df.groupby("track_id")["class"].agg(lambda s: s.value_counts().index[0])
    all_df["class"] = all_df["track_id"].map(cls)
    track_id, t, v = all_df["track_id"].to_numpy(), all_df["t"].to_numpy(), all_df[["vx", "vy"]].to_numpy()
    kin = kinematics(track_id, t, v)
    heading_deg = kin.heading_deg.copy()
    veh = (all_df["class"] != "person").to_numpy()
    if veh.any():
        # Vehicles: the speed-weighted heading of :mod:`.heading` across the seams; a joined track
        # that never moved keeps its chunks' (box-axis) heading.
        chunk_rad = np.radians(all_df["heading_deg"].to_numpy(np.float64)[veh])
        veh_cls = all_df["class"][veh].map(CLASS_INDEX).to_numpy(np.int64)
        own = smooth_headings(track_id[veh], t[veh], v[veh], chunk_rad, heading, veh_cls, steering=True)
        heading_deg[veh] = np.degrees(own) % 360.0
    all_df["speed"], all_df["accel"], all_df["heading_deg"] = kin.speed, kin.accel, heading_deg
    out: pd.DataFrame = all_df[list(file_columns(all_df))]
    return out
