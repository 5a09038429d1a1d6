"""Array aliases and road-user categories shared by the measures modules."""

from __future__ import annotations

from typing import Any, TypeAlias

import numpy as np
import numpy.typing as npt

FloatArray: TypeAlias = npt.NDArray[np.float64]
IntArray: TypeAlias = npt.NDArray[np.int64]
BoolArray: TypeAlias = npt.NDArray[np.bool_]
AnyArray: TypeAlias = npt.NDArray[Any]

#: Road-user categories (``Trajectories.track_category`` values).
PEDESTRIAN = 0
CYCLIST = 1
VEHICLE = 2
CATEGORY_NAMES = ("pedestrian", "cyclist", "vehicle")

#: The classes of the detections file and the category each belongs to.
CLASS_CATEGORY: dict[str, int] = {
    "person": PEDESTRIAN,
    "bicycle": CYCLIST,
    "car": VEHICLE,
    "motorcycle": VEHICLE,
    "bus": VEHICLE,
    "truck": VEHICLE,
}
#: Other tools' names for the same classes (drone data sets, simulators).
CLASS_ALIASES: dict[str, str] = {
    "pedestrian": "person",
    "ped": "person",
    "cyclist": "bicycle",
    "bike": "bicycle",
    "motorbike": "motorcycle",
    "van": "car",
}
#: Footprint (length, width) in metres used when a file has no size for a road user. A
#: pedestrian is a disc of diameter 0.6 m (radius 0.3 m, the issue's default).
DEFAULT_SIZE_M: dict[str, tuple[float, float]] = {
    "person": (0.6, 0.6),
    "bicycle": (1.8, 0.6),
    "car": (4.5, 1.8),
    "motorcycle": (2.2, 0.8),
    "bus": (12.0, 2.55),
    "truck": (10.0, 2.5),
}
