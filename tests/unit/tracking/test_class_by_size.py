"""A vehicle track's class: a vote over its whole life, and car versus large vehicle by its boxes."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from core.classes import CLASS_INDEX, DIMENSIONS, HEIGHTS
from core.fusion.detections import DetectionTable, concat_tables, table_from_records
from core.fusion.footprint import box_costs, cuboid_corners
from core.fusion.mapping import GroundMapping, mappings_from_site
from core.tracking.pipeline import PipelineConfig, _relabel, run
from simulation.cameras import default_rigs
from simulation.generate import site_dict
from simulation.layout import default_layout


def _mappings() -> dict[str, GroundMapping]:
    return dict(mappings_from_site(site_dict(default_layout(), default_rigs())))


def _dims(name: str) -> np.ndarray:
    c = CLASS_INDEX[name]
    return np.append(DIMENSIONS[c], HEIGHTS[c])


def _driving_records(true_class: str, label: str, mappings: dict[str, GroundMapping]) -> DetectionTable:
    """One vehicle of ``true_class``'s size driving north on the southern approach at 8 m/s (10 fps, 3 s),
    its boxes exactly as its cuboid projects in each harness camera, every box labelled ``label``."""
    tables = []
    for name, mapping in mappings.items():
        recs = []
        for f in range(30):
            centre = np.array([[-1.75, -30.0 + 0.8 * f]])
            corners = cuboid_corners(centre, np.radians([90.0]), _dims(true_class)[None, :])
            px = mapping.project_world(corners.reshape(-1, 3))  # type: ignore[attr-defined]
            w, h = mapping.image_size
            box = [float(px[:, 0].min()), float(px[:, 1].min()), float(px[:, 0].max()), float(px[:, 1].max())]
            inside = np.all(np.isfinite(px)) and box[0] > 2 and box[1] > 2 and box[2] < w - 2 and box[3] < h - 2
            objects = [{"class": label, "score": 0.8, "box": box, "keypoints": None}] if inside else []
            recs.append({"camera": name, "frame": f, "t": f / 10.0, "objects": objects})
        tables.append(table_from_records(recs, source=f"{name}.jsonl", camera=name))
    return concat_tables(tables)


def test_a_cuboid_explains_its_own_box_better_than_another_class_s() -> None:
    mapping = _mappings()["cam1"]
    centre, heading = np.array([[-1.75, -15.0]]), np.radians([90.0])
    for true_class, other in (("car", "truck"), ("truck", "car")):
        corners = cuboid_corners(centre, heading, _dims(true_class)[None, :])
        px = mapping.project_world(corners.reshape(-1, 3))  # type: ignore[attr-defined]
        box = np.array([[px[:, 0].min(), px[:, 1].min(), px[:, 0].max(), px[:, 1].max()]])
        start = centre + 0.5
        own = box_costs(mapping.project_world, box, start, heading, _dims(true_class)[None, :], mapping.image_size)  # type: ignore[attr-defined]
        wrong = box_costs(mapping.project_world, box, start, heading, _dims(other)[None, :], mapping.image_size)  # type: ignore[attr-defined]
        assert own[0] < 1.0
        assert wrong[0] > 10.0 * max(own[0], 0.1)


def test_box_costs_of_no_boxes_is_empty() -> None:
    mapping = _mappings()["cam1"]
    empty = np.zeros((0, 2))
    got = box_costs(mapping.project_world, np.zeros((0, 4)), empty, np.zeros(0), np.zeros((0, 3)), mapping.image_size)  # type: ignore[attr-defined]
    assert got.shape == (0,)


@pytest.mark.parametrize(("true_class", "label"), [("car", "truck"), ("truck", "car"), ("car", "car")])
def test_the_boxes_tell_a_car_from_a_truck_whatever_the_detector_says(true_class: str, label: str) -> None:
    mappings = _mappings()
    table = _driving_records(true_class, label, mappings)
    traj = run(table, mappings).trajectories
    assert traj["track_id"].nunique() == 1
    assert set(traj["class"]) == {true_class}
    assert traj["length"].iloc[0] == pytest.approx(DIMENSIONS[CLASS_INDEX[true_class]][0])


def test_without_the_size_check_the_detector_s_label_stands() -> None:
    mappings = _mappings()
    table = _driving_records("car", "truck", mappings)
    traj = run(table, mappings, dataclasses.replace(PipelineConfig(), class_by_size=False)).trajectories
    assert set(traj["class"]) == {"truck"}


def test_joined_pieces_take_the_vote_of_all_their_measurements_not_the_longest_piece_s() -> None:
    car, truck = CLASS_INDEX["car"], CLASS_INDEX["truck"]
    # Piece 0: 3 measurements voting truck at 0.3; piece 1: 2 voting car at 0.9; piece 2 alone, car.
    track = np.array([0, 0, 0, 1, 1, 2])
    voted = np.array([truck, truck, truck, car, car, car])
    score = np.array([0.3, 0.3, 0.3, 0.9, 0.9, 0.5])
    new_track, cls, n = _relabel(np.array([0, 0, 1]), track, voted, score)
    assert n == 2
    assert new_track.tolist() == [0, 0, 0, 0, 0, 1]
    assert cls.tolist() == [car, car]
