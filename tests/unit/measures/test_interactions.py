"""Interactions: the sweep over track pieces finds exactly what comparing every pair would."""

from __future__ import annotations

import itertools

import numpy as np
import pandas as pd
import pytest

from core.measures import VEHICLE, ConflictSettings, find_interactions, trajectories_from_frame
from core.measures.interactions import CHUNK_PAIR_STEPS, PIECE_ROWS

from .scenes import CAR, PED, rows, straight, ticks


def random_scene(seed: int, n_tracks: int = 40, extent: float = 300.0) -> pd.DataFrame:
    """Road users wandering over a large area with gaps in some tracks."""
    rng = np.random.default_rng(seed)
    parts = []
    for k in range(n_tracks):
        t0 = rng.uniform(0, 60)
        t = ticks(t0, t0 + rng.uniform(2, 40))
        if rng.random() < 0.3:  # a gap of a few ticks (lost by the tracker)
            cut = rng.integers(1, len(t) - 1)
            t = np.delete(t, np.arange(cut, min(cut + rng.integers(2, 30), len(t) - 1)))
        cls = rng.choice(["person", "bicycle", "car", "bus"])
        speed = {"person": 1.3, "bicycle": 5.0, "car": 11.0, "bus": 8.0}[cls]
        h = rng.uniform(-np.pi, np.pi)
        vx, vy = speed * np.cos(h), speed * np.sin(h)
        x0, y0 = rng.uniform(-extent / 2, extent / 2, 2)
        size = PED if cls == "person" else CAR
        parts.append(
            rows(
                k + 1,
                cls,
                t,
                x0 + vx * (t - t0),
                y0 + vy * (t - t0),
                np.full(len(t), vx),
                np.full(len(t), vy),
                size=size,
            )
        )
    return pd.concat(parts, ignore_index=True)


def brute_force(traj, settings: ConflictSettings) -> dict[tuple[int, int], list[int]]:
    """Common ticks within the distance of every analysed pair, by comparing every pair of rows."""
    out: dict[tuple[int, int], list[int]] = {}
    for a, b in itertools.combinations(range(traj.n_tracks), 2):
        if VEHICLE not in (traj.track_category[a], traj.track_category[b]):  # the default pair kinds
            continue
        ra, rb = traj.rows(a), traj.rows(b)
        common, ia, ib = np.intersect1d(traj.step[ra], traj.step[rb], return_indices=True)
        d = np.hypot(traj.x[ra][ia] - traj.x[rb][ib], traj.y[ra][ia] - traj.y[rb][ib])
        steps = list(common[d <= settings.max_distance_m])
        if steps:
            out[(a, b)] = steps
    return out


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_interactions_are_exactly_the_common_ticks_within_the_distance(seed: int) -> None:
    traj = trajectories_from_frame(random_scene(seed))
    settings = ConflictSettings(max_distance_m=40.0)
    found = find_interactions(traj, settings)
    expected = brute_force(traj, settings)
    max_gap = round(settings.max_gap_s / traj.dt)
    runs = []
    for (a, b), steps in expected.items():
        start = steps[0]
        for prev, cur in itertools.pairwise([*steps, None]):
            if cur is None or cur - prev > max_gap:
                runs.append((a, b, start, prev))
                start = cur
    got = sorted(
        zip(
            found.track_a.tolist(),
            found.track_b.tolist(),
            found.start_step.tolist(),
            found.end_step.tolist(),
            strict=True,
        )
    )
    assert got == sorted(runs)
    assert len(runs) > 5  # the scene does have interactions
    # n_steps counts the ticks within the distance.
    counted: dict[tuple[int, int], int] = {}
    for a, b, n in zip(found.track_a.tolist(), found.track_b.tolist(), found.n_steps.tolist(), strict=True):
        counted[(a, b)] = counted.get((a, b), 0) + n
    assert counted == {pair: len(steps) for pair, steps in expected.items()}


def test_pedestrian_pairs_are_not_interactions_but_pedestrian_vehicle_pairs_are() -> None:
    t = ticks(0, 5)
    traj = trajectories_from_frame(
        pd.concat(
            [
                straight(1, "person", at=(0, 0), velocity=(1, 0), t=t, size=PED),
                straight(2, "person", at=(0, 2), velocity=(1, 0), t=t, size=PED),
                straight(3, "car", at=(0, 10), velocity=(1, 0), t=t, size=CAR),
            ]
        )
    )
    found = find_interactions(traj)
    pairs = {(traj.track_ids[a], traj.track_ids[b]) for a, b in zip(found.track_a, found.track_b, strict=True)}
    assert pairs == {(1, 3), (2, 3)}
    everyone = ConflictSettings(pair_kinds=(("pedestrian", "pedestrian"), ("pedestrian", "vehicle")))
    assert len(find_interactions(traj, everyone)) == 3


def test_a_pair_that_drifts_apart_and_back_is_two_interactions() -> None:
    t = ticks(0, 30)
    y = np.where((t > 10) & (t < 20), 100.0, 0.0)  # 100 m away for 10 s
    traj = trajectories_from_frame(
        pd.concat(
            [
                straight(1, "car", at=(0, -5), velocity=(0.5, 0), t=t, size=CAR),
                rows(2, "car", t, 0.5 * t, y, np.full(len(t), 0.5), np.zeros(len(t)), size=CAR),
            ]
        )
    )
    found = find_interactions(traj)
    assert len(found) == 2
    assert list(found.end_step - found.start_step + 1) == list(found.n_steps)


def test_long_tracks_are_cut_into_pieces_and_chunks_without_losing_ticks(monkeypatch) -> None:
    import core.measures.interactions as module

    t = ticks(0, 60)
    traj = trajectories_from_frame(
        pd.concat(
            [
                straight(1, "car", at=(0, 0), velocity=(0.1, 0), t=t, size=CAR),
                straight(2, "car", at=(5, 0), velocity=(0.1, 0), t=t, size=CAR),
            ]
        )
    )
    assert len(t) > 4 * PIECE_ROWS
    monkeypatch.setattr(module, "CHUNK_PAIR_STEPS", 97)  # many chunks, boundaries inside the run
    found = find_interactions(traj)
    assert CHUNK_PAIR_STEPS > 97
    assert len(found) == 1
    assert found.n_steps[0] == len(t)
