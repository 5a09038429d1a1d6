"""Array aliases shared by the measures modules, and the measures' view of the road-user classes.

The classes, their conflict categories and their footprints are :mod:`core.classes` (the one table that
fusion and tracking read too); this module only names them as the measures use them.
"""

from __future__ import annotations

from typing import Any, Final, TypeAlias

import numpy as np
import numpy.typing as npt

from ..classes import CATEGORY_NAMES, CLASS_ALIASES, CLASS_CATEGORY, CYCLIST, FOOTPRINT_M, PEDESTRIAN, VEHICLE

FloatArray: TypeAlias = npt.NDArray[np.float64]
IntArray: TypeAlias = npt.NDArray[np.int64]
BoolArray: TypeAlias = npt.NDArray[np.bool_]
AnyArray: TypeAlias = npt.NDArray[Any]

#: Footprint (length, width) in metres used when a trajectories file has no size for a road user: the
#: class's footprint of :data:`core.classes.FOOTPRINT_M`, the size the tracker writes for it too.
DEFAULT_SIZE_M: Final[dict[str, tuple[float, float]]] = FOOTPRINT_M

__all__ = [
    "CATEGORY_NAMES",
    "CLASS_ALIASES",
    "CLASS_CATEGORY",
    "CYCLIST",
    "DEFAULT_SIZE_M",
    "PEDESTRIAN",
    "VEHICLE",
    "AnyArray",
    "BoolArray",
    "FloatArray",
    "IntArray",
]
