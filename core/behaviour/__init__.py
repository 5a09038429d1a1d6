"""Pedestrian behaviour from the trajectories and key points: where people cross the road (on, near or away from a
crosswalk, and how long they waited at the kerb), the hot spots where many cross outside the crosswalks, and the
flows between the corners (:mod:`.crossings`, :mod:`.hotspots`, :mod:`.flows`); which way they face and whether
they looked (:mod:`.orientation`, :mod:`.attention`); where they stand and how they move over many studies
(:mod:`.activity`). Pure numpy (and scipy): no Django."""

from .crossings import (
    ALL_COLUMNS,
    CROSSING_COLUMNS,
    KINDS,
    Crossing,
    Roadway,
    read_crossings,
    roadway_of,
    study_crossings,
    track_road_crossings,
    write_crossings,
)
from .flows import flow_edges, od_matrix, with_nodes
from .hotspots import HotSpot, hot_spot_table, hot_spots

__all__ = [
    "ALL_COLUMNS",
    "CROSSING_COLUMNS",
    "KINDS",
    "Crossing",
    "HotSpot",
    "Roadway",
    "flow_edges",
    "hot_spot_table",
    "hot_spots",
    "od_matrix",
    "read_crossings",
    "roadway_of",
    "study_crossings",
    "track_road_crossings",
    "with_nodes",
    "write_crossings",
]
