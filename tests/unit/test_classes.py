"""The one table of road-user classes (``core.classes``): every stage reads the same classes and sizes.

Before it there were two tables that disagreed (the tracker wrote a 0.5 m pedestrian, an 8 m truck and a
2.5 m wide bus into the trajectories file; the measures assumed 0.6 m, 10 m and 2.55 m for a file without
sizes) and two class lists.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import core.classes
import core.fusion.detections
import core.measures._types
import core.measures.trajectories
import core.perception.detections
import core.tracking.trajectories
from core.classes import (
    CATEGORY_NAMES,
    CLASS_CATEGORY,
    CLASS_GROUP,
    CLASS_INDEX,
    CLASS_TABLE,
    CLASSES,
    DIMENSIONS,
    FOOTPRINT_M,
    HEIGHTS,
    PERSON,
    VEHICLE,
)
from core.measures import trajectories_from_frame
from core.tracking.trajectories import trajectories_frame
from simulation import conflict_eval, staging
from simulation.generate import congested, generate_scene


def test_the_class_list_is_one_tuple_that_every_stage_shares() -> None:
    assert tuple(c.name for c in CLASS_TABLE) == CLASSES
    assert core.perception.detections.ROAD_USER_CLASSES is CLASSES
    assert core.fusion.detections.CLASSES is CLASSES
    assert core.tracking.trajectories.CLASSES is CLASSES
    assert tuple(CLASS_CATEGORY) == CLASSES
    assert tuple(core.measures._types.DEFAULT_SIZE_M) == CLASSES
    assert [CLASS_INDEX[name] for name in CLASSES] == list(range(len(CLASSES)))
    assert CLASSES[PERSON] == "person"


def test_the_measures_and_the_tracker_read_the_same_footprint_for_every_class() -> None:
    assert core.measures._types.DEFAULT_SIZE_M is FOOTPRINT_M
    for i, name in enumerate(CLASSES):
        assert FOOTPRINT_M[name] == tuple(DIMENSIONS[i].tolist()), name


def test_a_file_without_sizes_gets_the_sizes_the_tracker_writes() -> None:
    """Every class through both paths: the tracker's file (``length, width`` from the table, as
    ``core.tracking.pipeline`` writes them) and the same file without sizes read by the measures."""
    n_steps = 10
    cls = np.repeat(np.arange(len(CLASSES)), n_steps)
    track = cls.copy()
    frame = np.tile(np.arange(n_steps), len(CLASSES))
    t = frame / 10.0
    state = np.column_stack([t * 1.0, track * 20.0, np.ones_like(t), np.zeros_like(t)])
    ones = np.ones_like(t)
    written = trajectories_frame(track, cls, frame, t, state, ones, 0 * ones, 0 * ones, DIMENSIONS[cls])
    with_sizes = trajectories_from_frame(written)
    without = trajectories_from_frame(written.drop(columns=["length", "width"]))
    np.testing.assert_array_equal(without.length, with_sizes.length)
    np.testing.assert_array_equal(without.width, with_sizes.width)
    np.testing.assert_array_equal(without.half_length, with_sizes.half_length)
    names = np.asarray(without.track_class)[without.track]
    np.testing.assert_array_equal(without.length, [FOOTPRINT_M[c][0] for c in names])


def test_a_pedestrian_is_the_same_disc_everywhere() -> None:
    length, width = FOOTPRINT_M["person"]
    assert length == width  # the Trajectories file gives a pedestrian's disc diameter twice
    radius = max(length, width) / 2
    assert radius == core.measures.trajectories.DEFAULT_PEDESTRIAN_RADIUS_M  # a file with sizes of 0
    assert radius == staging.PED_RADIUS  # the staged near-misses are designed with it


def test_the_simulated_world_draws_its_sizes_from_the_table() -> None:
    truth = generate_scene(congested(seed=11, duration_s=4)).truth
    people = truth[truth["class"] == "person"]
    assert len(people) > 0
    assert set(zip(people["length"], people["width"], strict=True)) == {FOOTPRINT_M["person"]}
    vehicles = truth[truth["class"] != "person"].groupby("track_id").first()
    typical = np.array([FOOTPRINT_M[c] for c in vehicles["class"]])
    ratio = vehicles[["length", "width"]].to_numpy() / typical
    assert np.all((ratio >= 0.85) & (ratio <= 1.15))  # each vehicle varies about its class's footprint


# The figures and their sources are in core/classes.py's docstring; a change to one is a decision, made there.
@pytest.mark.parametrize(
    "name,length,width,height",
    [
        ("person", 0.6, 0.6, 1.7),  # the disc holding the HCM body ellipse 0.5 x 0.6 m
        ("bicycle", 1.8, 0.6, 1.7),  # Mn/DOT: 1.5-1.8 m long, 0.61 m handlebars; with the rider
        ("car", 4.5, 1.8, 1.5),  # a typical mid-size car (not AASHTO P, 5.8 x 2.1 m)
        ("motorcycle", 2.2, 0.9, 1.5),  # SUMO's default motorcycle
        ("bus", 12.2, 2.6, 3.2),  # AASHTO CITY-BUS
        ("truck", 9.1, 2.4, 3.4),  # AASHTO SU-30
    ],
)
def test_the_table_holds_the_documented_figures(name: str, length: float, width: float, height: float) -> None:
    i = CLASS_INDEX[name]
    assert DIMENSIONS[i].tolist() == [length, width]
    assert HEIGHTS[i] == height
    assert f"**{name}** {length:g} × {width:g} m, {height:g} m" in (core.classes.__doc__ or "")


def test_association_groups_and_conflict_categories_are_two_columns() -> None:
    group = dict(zip(CLASSES, CLASS_GROUP.tolist(), strict=True))
    assert group == {"person": 0, "bicycle": 1, "motorcycle": 1, "car": 2, "bus": 2, "truck": 2}
    assert {name: CATEGORY_NAMES[c] for name, c in CLASS_CATEGORY.items()} == {
        "person": "pedestrian",
        "bicycle": "cyclist",
        "motorcycle": "vehicle",
        "car": "vehicle",
        "bus": "vehicle",
        "truck": "vehicle",
    }
    assert {name for name, c in CLASS_CATEGORY.items() if c == VEHICLE} == conflict_eval.VEHICLES


def test_the_shared_arrays_cannot_be_changed_in_place() -> None:
    for array in (CLASS_GROUP, DIMENSIONS, HEIGHTS):
        with pytest.raises(ValueError, match="read-only"):
            array[0] = 0


def test_the_classes_and_their_sizes_are_written_down_once() -> None:
    repo = Path(__file__).resolve().parents[2]
    assert not (repo / "core" / "fusion" / "classes.py").exists()
    # The class list as a literal, or a per-class size table (a class name mapped to a pair of numbers).
    # (Subsets such as perception's vehicle classes, and per-class settings such as gates, are not copies.)
    copies = [
        str(path.relative_to(repo))
        for folder in ("core", "simulation")
        for path in sorted((repo / folder).rglob("*.py"))
        if path.name != "classes.py"
        and (
            '"person", "bicycle", "car", "motorcycle", "bus", "truck"' in path.read_text()
            or re.search(r'"(bus|truck)": \(\d', path.read_text())
        )
    ]
    assert copies == []


def test_an_alias_class_gets_the_footprint_of_its_class() -> None:
    df = pd.DataFrame(
        {
            "track_id": [1] * 5,
            "class": ["van"] * 5,
            "t": np.arange(5) / 10,
            "x": np.arange(5) * 1.0,
            "y": np.zeros(5),
        }
    )
    traj = trajectories_from_frame(df)
    assert (traj.length[0], traj.width[0]) == FOOTPRINT_M["car"]
