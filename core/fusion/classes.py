"""Road-user classes shared by projection, fusion, tracking and the scene generator.

The class names are the Detections-file classes of ``shared/design.md``. Dimensions are the
average footprints the seed paper completes missing vehicle key points with (metres).
"""

from __future__ import annotations

from typing import Final

import numpy as np
import numpy.typing as npt

#: Detections-file classes, in a fixed order: arrays store a class as its index here (int8).
CLASSES: Final[tuple[str, ...]] = ("person", "bicycle", "car", "motorcycle", "bus", "truck")
CLASS_INDEX: Final[dict[str, int]] = {name: i for i, name in enumerate(CLASSES)}
PERSON: Final[int] = CLASS_INDEX["person"]

#: Association groups: detections (and tracks) are only matched within one group, because a
#: detector confuses car/bus/truck and bicycle/motorcycle far more often than person/vehicle.
#: 0 = pedestrians, 1 = two-wheelers, 2 = motor vehicles.
CLASS_GROUP: Final[npt.NDArray[np.int8]] = np.array([0, 1, 2, 1, 2, 2], dtype=np.int8)

#: Average footprint (length, width) in metres per class; a pedestrian is a 0.5 m disc.
CLASS_DIMENSIONS_M: Final[dict[str, tuple[float, float]]] = {
    "person": (0.5, 0.5),
    "bicycle": (1.8, 0.6),
    "car": (4.5, 1.8),
    "motorcycle": (2.2, 0.8),
    "bus": (12.0, 2.5),
    "truck": (8.0, 2.5),
}
#: Average height in metres per class (a cyclist or motorcyclist includes the rider).
CLASS_HEIGHT_M: Final[dict[str, float]] = {
    "person": 1.7,
    "bicycle": 1.7,
    "car": 1.5,
    "motorcycle": 1.5,
    "bus": 3.2,
    "truck": 3.4,
}

#: (C, 2) float64 average (length, width) per class index.
DIMENSIONS: Final[npt.NDArray[np.float64]] = np.array([CLASS_DIMENSIONS_M[c] for c in CLASSES])
#: (C,) float64 average height per class index.
HEIGHTS: Final[npt.NDArray[np.float64]] = np.array([CLASS_HEIGHT_M[c] for c in CLASSES])


def class_index(name: str) -> int:
    """Index of ``name`` in :data:`CLASSES`; raises ``KeyError`` naming the allowed classes."""
    try:
        return CLASS_INDEX[name]
    except KeyError:
        raise KeyError(f"unknown class {name!r}; expected one of {', '.join(CLASSES)}") from None


def per_class(values: dict[str, float], default: float | None = None) -> npt.NDArray[np.float64]:
    """(C,) array of a per-class setting, in :data:`CLASSES` order.

    Raises:
        ValueError: if a class is missing and no ``default`` is given, or a name is unknown.
    """
    unknown = set(values) - set(CLASSES)
    if unknown:
        raise ValueError(f"unknown classes {sorted(unknown)}; expected names from {CLASSES}")
    out = np.empty(len(CLASSES))
    for i, name in enumerate(CLASSES):
        if name in values:
            out[i] = float(values[name])
        elif default is not None:
            out[i] = default
        else:
            raise ValueError(f"missing a value for class {name!r}")
    return out
