"""Online tracker: birth, deletion, gap bridging, class vote, injected transform."""

from __future__ import annotations

import numpy as np

from core.classes import CLASS_GROUP, CLASS_INDEX, PERSON
from core.fusion.associate import FusedObservations
from core.tracking.tracker import track_detections, track_observations
from core.tracking.tracker_config import AffineTransform, TrackerConfig

CAR, TRUCK = CLASS_INDEX["car"], CLASS_INDEX["truck"]


def observations(rows: list[tuple[int, float, float, int]], sigma: float = 0.1) -> FusedObservations:
    """rows of (slot, x, y, class) at 15 Hz."""
    rows = sorted(rows)
    n = len(rows)
    slot = np.array([r[0] for r in rows], np.int64)
    cls = np.array([r[3] for r in rows], np.int64)
    return FusedObservations(
        slot=slot,
        t=slot / 15.0,
        xy=np.array([[r[1], r[2]] for r in rows]).reshape(n, 2),
        cov=np.tile(np.eye(2) * sigma**2, (n, 1, 1)),
        cls=cls,
        group=CLASS_GROUP[cls].astype(np.int64),
        score=np.full(n, 0.9),
        cameras=np.ones(n, np.int64),
        n_members=np.ones(n, np.int64),
        member_cluster=np.arange(n),
        rate_hz=15.0,
        origin_s=0.0,
    )


def walker(
    x0: float, y0: float, vx: float, vy: float, slots: range, cls: int = PERSON
) -> list[tuple[int, float, float, int]]:
    return [(k, x0 + vx * k / 15, y0 + vy * k / 15, cls) for k in slots]


def test_no_observations_give_no_tracks() -> None:
    out = track_observations(observations([]))
    assert out.n_tracks == 0
    assert out.cluster_track.size == 0


def test_a_track_is_born_only_after_enough_hits() -> None:
    one_off = [(5, 3.0, 3.0, PERSON)]
    steady = walker(0, 0, 1.2, 0, range(3))
    out = track_observations(observations(one_off + steady), TrackerConfig(min_hits=3))
    assert out.n_tracks == 1
    fo = observations(one_off + steady)
    ghost = int(np.nonzero(fo.slot == 5)[0][0])
    assert out.cluster_track[ghost] == -1
    assert set(out.cluster_track[fo.slot < 3].tolist()) == {0}  # its first hits belong to it too


def test_two_people_crossing_keep_their_identities() -> None:
    a = walker(-3, 0, 1.3, 0, range(0, 70))
    b = walker(3, 0.5, -1.3, 0, range(0, 70))
    fo = observations(a + b, sigma=0.05)
    out = track_observations(fo)
    assert out.n_tracks == 2
    first = out.cluster_track[fo.xy[:, 0] < -2.0]
    last = out.cluster_track[fo.xy[:, 0] > 2.0]
    # Each person's first and last observations carry the same id.
    by_start = {round(y, 1): tid for (x, y), tid in zip(fo.xy[fo.xy[:, 0] < -2.0], first, strict=True) if x < -2.0}
    by_end = {round(y, 1): tid for (x, y), tid in zip(fo.xy[fo.xy[:, 0] > 2.0], last, strict=True)}
    assert by_start == by_end


def test_a_gap_of_one_and_a_half_seconds_is_bridged_with_the_same_id() -> None:
    rows = walker(0, 0, 1.2, 0, range(0, 30)) + walker(0, 0, 1.2, 0, range(52, 80))
    out = track_observations(observations(rows))
    assert out.n_tracks == 1


def test_a_track_ends_after_its_miss_budget() -> None:
    rows = walker(0, 0, 1.2, 0, range(0, 30)) + walker(0, 0, 1.2, 0, range(90, 120))
    out = track_observations(observations(rows), TrackerConfig(max_coast_s={"person": 2.0}))
    assert out.n_tracks == 2


def test_a_vehicle_track_unseen_for_two_seconds_ends_instead_of_taking_the_next_vehicle() -> None:
    # A car drives east at 6 m/s and is lost at 2 s; 2 s later another car shows up 3 m from where the first
    # one's prediction is, driving north. A coasting budget of 2.5 s let the first track take it over.
    first = walker(0, 0, 6.0, 0, range(0, 30), CAR)
    other = [(k, 24.0, -3.0 + 6.0 * (k - 60) / 15, CAR) for k in range(60, 90)]
    fo = observations(first + other, sigma=0.3)
    out = track_observations(fo)
    assert out.n_tracks == 2
    assert out.cluster_track[0] != out.cluster_track[-1]
    # A pedestrian's budget is longer: people hidden in a group reappear close by.
    assert TrackerConfig().max_coast_s["person"] > TrackerConfig().max_coast_s["car"]


def test_the_class_is_the_vote_over_the_track() -> None:
    rows = walker(0, 0, 8.0, 0, range(0, 20), CAR)
    rows[3] = (rows[3][0], rows[3][1], rows[3][2], TRUCK)  # one frame says truck
    out = track_observations(observations(rows, sigma=0.3))
    assert out.n_tracks == 1
    assert out.track_class.tolist() == [CAR]


def test_a_person_and_a_car_on_the_same_spot_are_different_tracks() -> None:
    rows = walker(0, 0, 1.0, 0, range(10)) + walker(0, 0, 1.0, 0, range(10), CAR)
    assert track_observations(observations(rows)).n_tracks == 2


def test_the_coordinate_transform_is_injected() -> None:
    rows = walker(0, 0, 1.0, 0, range(10))
    shift = AffineTransform(A=np.eye(2) * 1000.0, b=np.array([5e5, 0.0]))  # metres -> millimetres
    # With positions in mm, the metre gates no longer match: every frame opens its own track.
    assert track_observations(observations(rows), transform=shift).n_tracks == 0
    assert track_observations(observations(rows)).n_tracks == 1


def detections(rows: list[tuple[int, int, float, float, float, int]]) -> tuple[FusedObservations, dict]:  # type: ignore[type-arg]
    """rows of (slot, camera, x, y, sigma, cluster) -> (fused, per-detection arrays) at 15 Hz.

    Only what :func:`track_detections` reads of the association is filled in: the slots of the
    clusters and each detection's cluster (``cluster`` numbers must follow the slots' order)."""
    n = len(rows)
    cl = np.array([r[5] for r in rows], np.int64)
    n_c = int(cl.max()) + 1
    c_slot = np.zeros(n_c, np.int64)
    c_slot[cl] = [r[0] for r in rows]
    fo = FusedObservations(
        slot=c_slot,
        t=c_slot / 15.0,
        xy=np.zeros((n_c, 2)),
        cov=np.tile(np.eye(2), (n_c, 1, 1)),
        cls=np.zeros(n_c, np.int64),
        group=np.zeros(n_c, np.int64),
        score=np.full(n_c, 0.9),
        cameras=np.ones(n_c, np.int64),
        n_members=np.ones(n_c, np.int64),
        member_cluster=cl,
        rate_hz=15.0,
        origin_s=0.0,
    )
    arrays = {
        "t": np.array([r[0] / 15.0 for r in rows]),
        "xy": np.array([[r[2], r[3]] for r in rows]),
        "cov": np.array([np.eye(2) * r[4] ** 2 for r in rows]),
        "camera": np.array([r[1] for r in rows]),
        "cls": np.zeros(n, np.int64),
        "score": np.full(n, 0.9),
    }
    return fo, arrays


def test_a_half_hidden_persons_vague_detection_merged_into_the_neighbours_cluster_goes_to_its_own_track() -> None:
    # A walks 0.75 m beside B. In slots 20..27 the two precise cameras lose A; the third sees A
    # only by a vague box-based point, pulled 0.25 m towards B, which association put into B's cluster.
    rows, cluster = [], 0
    for k in range(45):
        x = 1.3 * k / 15
        hidden = 20 <= k < 28
        rows += [(k, 0, x, 0.0, 0.05, cluster), (k, 1, x, 0.0, 0.05, cluster)]
        if hidden:
            rows.append((k, 2, x, 0.5, 0.3, cluster))
        cluster += 1
        if not hidden:
            rows += [(k, 0, x, 0.75, 0.05, cluster), (k, 1, x, 0.75, 0.05, cluster)]
            cluster += 1
    fo, a = detections(rows)
    out = track_detections(fo, **a)
    assert out.n_tracks == 2
    assert out.detection_track is not None
    person_a = a["xy"][:, 1] > 0.4
    assert len(set(out.detection_track[person_a].tolist())) == 1
    assert len(set(out.detection_track[~person_a].tolist())) == 1


def test_a_track_takes_at_most_one_detection_per_camera_in_a_slot() -> None:
    # One person seen by camera 0, plus a second camera-0 detection 0.3 m away in every slot
    # (a neighbour): they cannot both feed the person's track.
    rows, cluster = [], 0
    for k in range(30):
        x = 1.2 * k / 15
        rows += [(k, 0, x, 0.0, 0.05, cluster), (k, 0, x, 0.3, 0.05, cluster + 1)]
        cluster += 2
    fo, a = detections(rows)
    out = track_detections(fo, **a)
    assert out.detection_track is not None
    assert out.n_tracks == 2
    slot = np.rint(a["t"] * 15).astype(int)
    for k in range(3, 30):
        assert len(set(out.detection_track[slot == k].tolist())) == 2


def test_a_car_detection_called_truck_feeds_the_cars_track_at_the_car_height() -> None:
    # A car drives east 40 m north of a camera standing at the origin (10 m up), seen every
    # slot; in every third slot the detector says "truck", and the first-pass position (the ray
    # cut at half the truck height) lands 4.1 m nearer the camera. With the cameras' positions
    # the tracker compares such a detection at the track's class height: one track.
    rows, cls = [], []
    for k in range(45):
        x = 6.0 * k / 15
        as_truck = k % 3 == 2
        scale = (10.0 - 1.7) / (10.0 - 0.75) if as_truck else 1.0
        rows.append((k, 0, x * scale, 40.0 * scale, 0.2, k))
        cls.append(TRUCK if as_truck else CAR)
    fo, a = detections(rows)
    a["cls"] = np.array(cls, np.int64)
    fo = FusedObservations(**{**fo.__dict__, "cls": a["cls"], "group": CLASS_GROUP[a["cls"]].astype(np.int64)})
    origin = np.tile([0.0, 0.0, 10.0], (len(rows), 1))
    with_origin = track_detections(fo, **a, origin=origin)
    assert with_origin.n_tracks == 1
    assert with_origin.track_class[0] == CAR
    assert with_origin.detection_track is not None
    assert np.all(with_origin.detection_track[3:] == 0)
    without = track_detections(fo, **a)
    assert without.detection_track is not None
    assert np.any(without.detection_track[3:] != 0)
