"""The tracker's settings, its injected coordinate transform and its result (:mod:`.tracker`).

Kept apart from the tracker's algorithm so that callers that configure it or read its result (the pipeline, the
workers' settings) do not need the tracker itself.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from .kalman import FloatArray

IntArray = np.ndarray


class PointTransform(Protocol):
    """Maps observations into the tracking frame: ``(xy (n, 2), cov (n, 2, 2)) -> same``."""

    def __call__(self, xy: FloatArray, cov: FloatArray) -> tuple[FloatArray, FloatArray]: ...


def identity_transform(xy: FloatArray, cov: FloatArray) -> tuple[FloatArray, FloatArray]:
    """The default :class:`PointTransform`: track in the observations' own frame."""
    return xy, cov


@dataclass(frozen=True)
class AffineTransform:
    """``xy -> A xy + b`` with ``cov -> A cov A^T`` (e.g. plan metres -> a local site frame)."""

    A: FloatArray
    b: FloatArray

    def __call__(self, xy: FloatArray, cov: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Apply to (n, 2) points and (n, 2, 2) covariances."""
        return xy @ self.A.T + self.b, self.A @ cov @ self.A.T


@dataclass(frozen=True)
class TrackerConfig:
    """Settings of :class:`Tracker` (per-class dicts use the Detections-file class names).

    Attributes:
        process_noise: white-noise acceleration spectral density ``q`` per class, m^2/s^3.
        speed_sigma: prior standard deviation of a new track's velocity per class, m/s.
        gate_m: largest distance from a track's prediction to a measurement, per class, m.
        gate_growth_mps: the distance gate grows by this much per second of coasting, m/s.
        mahalanobis_gate: largest squared Mahalanobis distance (chi-square, 2 dof).
        min_hits: hits that confirm a tentative track.
        tentative_max_misses: consecutive missed slots that drop a tentative track.
        max_coast_s: seconds without an update after which a confirmed track ends, per class. A motor
            vehicle's is short (1.5 s): a moving vehicle's prediction travels 10-20 m in that time with a
            gate that keeps growing, and on the demo's pixels a turning truck's track that coasted for
            2.5 s took over the next car that reappeared near its prediction (one track, two vehicles, a
            sideways slide and a false conflict); a vehicle hidden for longer is joined again by gap
            bridging (:func:`.stitch.link_tracklets`), which sees both ends. People keep 3 s: they walk
            1.5 m/s, and a group's member hidden behind another is found again close by.
        tentative_penalty: added to the cost of tentative tracks, so confirmed ones win ties.
        manoeuvre_m: 1-sigma added (per axis) to the gating covariance only, per class: a person
            turning a corner or a car braking leaves the constant-velocity prediction by more
            than its covariance says when measurements are precise; this keeps such tracks. It
            is also in the cost, so it is kept small for pedestrians (0.15 m): a wide margin makes
            the neighbour 0.75 m away in a crowd look almost as likely as the right person.
    """

    process_noise: dict[str, float] = field(
        default_factory=lambda: {"person": 0.5, "bicycle": 1.0, "motorcycle": 3.0, "car": 3.0, "bus": 1.5, "truck": 1.5}
    )
    speed_sigma: dict[str, float] = field(
        default_factory=lambda: {
            "person": 1.5,
            "bicycle": 5.0,
            "motorcycle": 10.0,
            "car": 10.0,
            "bus": 8.0,
            "truck": 8.0,
        }
    )
    gate_m: dict[str, float] = field(
        default_factory=lambda: {"person": 1.5, "bicycle": 2.5, "motorcycle": 3.0, "car": 3.5, "bus": 5.0, "truck": 5.0}
    )
    gate_growth_mps: float = 1.0
    mahalanobis_gate: float = 16.0
    min_hits: int = 3
    tentative_max_misses: int = 2
    max_coast_s: dict[str, float] = field(
        default_factory=lambda: {"person": 3.0, "bicycle": 2.5, "motorcycle": 1.5, "car": 1.5, "bus": 1.5, "truck": 1.5}
    )
    tentative_penalty: float = 2.0
    manoeuvre_m: dict[str, float] = field(
        default_factory=lambda: {
            "person": 0.15,
            "bicycle": 0.5,
            "motorcycle": 0.8,
            "car": 0.8,
            "bus": 0.8,
            "truck": 0.8,
        }
    )


@dataclass(frozen=True, eq=False)
class TrackAssignment:
    """Result of :func:`track_detections` / :func:`track_observations`.

    Attributes:
        cluster_track: (C,) int64 confirmed track of each fused observation, or -1 (with
            detection-level tracking: the track that took most of the cluster's detections).
        track_class: (T,) int64 class of each track by score-weighted vote.
        track_group: (T,) int64 class group of each track.
        detection_track: (N,) int64 confirmed track of each detection-table row, or -1; None
            when the tracker ran on fused observations.
    """

    cluster_track: IntArray
    track_class: IntArray
    track_group: IntArray
    detection_track: IntArray | None = None

    @property
    def n_tracks(self) -> int:
        """Number of confirmed tracks (T)."""
        return int(self.track_class.shape[0])
