"""What a model wants as input: layout, element type and normalisation, from the manifest.

Each adapter has defaults (MoveNet: NHWC int32 0–255; CenterNet: NHWC float 0–255; Ultralytics
YOLO: NCHW float 0–1, grey-padded and centred; NanoDet: NCHW float BGR with its mean/std); a
manifest entry's ``preprocess`` object overrides any of them, e.g. ``{"layout": "NCHW", "scale":
0.00392156862745098, "mean": [0.485, 0.456, 0.406], "std": [0.229, 0.224, 0.225], "pad_value": 114,
"center": true, "input_size": [640, 640], "channel_order": "RGB"}``.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, fields, replace
from functools import cached_property
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .errors import ModelFileError
from .models import LoadedModel


@dataclass(frozen=True)
class Preprocess:
    """How an RGB uint8 canvas (H, W, 3) becomes the model's input tensor (batch of one)."""

    layout: str = "NHWC"  # or "NCHW"
    dtype: str = "float32"  # or "int32", "uint8"
    scale: float = 1.0  # multiply 0–255 values by this …
    mean: tuple[float, float, float] | None = None  # … then subtract (per channel, after scaling)
    std: tuple[float, float, float] | None = None  # … then divide
    pad_value: int = 0
    center: bool = False
    input_size: tuple[int, int] | None = None  # (width, height) when the model's axes are free
    #: "RGB" or "BGR": the model's channel order; ``mean`` and ``std`` are given in that order.
    channel_order: str = "RGB"

    def tensor(self, canvas: NDArray[np.uint8]) -> NDArray[Any]:
        """(H, W, 3) RGB uint8 → (1, H, W, 3) or (1, 3, H, W) of ``dtype``, channels in ``channel_order``."""
        if self.channel_order == "BGR":
            canvas = canvas[..., ::-1]
        elif self.channel_order != "RGB":
            raise ValueError(f"channel_order must be 'RGB' or 'BGR', not {self.channel_order!r}")
        if self.mean is not None or self.std is not None:
            return self._from_table(canvas)
        if self.dtype in ("int32", "uint8") and self.mean is None and self.std is None and self.scale == 1.0:
            array: NDArray[Any] = canvas.astype(self.dtype)
        else:
            array = canvas.astype(np.float32)
            if self.scale != 1.0:
                array *= np.float32(self.scale)
            if self.mean is not None:
                array -= np.asarray(self.mean, dtype=np.float32)
            if self.std is not None:
                array /= np.asarray(self.std, dtype=np.float32)
            array = array.astype(self.dtype, copy=False)
        if self.layout == "NCHW":
            array = array.transpose(2, 0, 1)
        return np.ascontiguousarray(array[None])

    @cached_property
    def _table(self) -> NDArray[Any]:
        """(3, 256): each channel's input value for each 0–255 pixel value, by the same float32 steps."""
        values = np.repeat(np.arange(256, dtype=np.float32)[:, None], 3, axis=1)
        if self.scale != 1.0:
            values *= np.float32(self.scale)
        if self.mean is not None:
            values -= np.asarray(self.mean, dtype=np.float32)
        if self.std is not None:
            values /= np.asarray(self.std, dtype=np.float32)
        return np.ascontiguousarray(values.astype(self.dtype).T)

    def _from_table(self, canvas: NDArray[np.uint8]) -> NDArray[Any]:
        """Per-channel normalisation as a look-up of the uint8 values: bit-identical to the float maths per pixel,
        and faster (NanoDet's BGR mean/std at 416²: 3.7 instead of 9.6 ms on the shared 2-core box)."""
        h, w = canvas.shape[:2]
        out = np.empty((1, 3, h, w) if self.layout == "NCHW" else (1, h, w, 3), dtype=self._table.dtype)
        for c in range(3):
            np.take(self._table[c], canvas[..., c], out=out[0, c] if self.layout == "NCHW" else out[0, ..., c])
        return out


def preprocess_for(model: LoadedModel, defaults: Preprocess) -> Preprocess:
    """``defaults`` overridden by the manifest entry's ``preprocess`` object (unknown keys refused)."""
    overrides: Mapping[str, Any] = model.spec.preprocess
    known = {f.name for f in fields(Preprocess)}
    unknown = set(overrides) - known
    if unknown:
        raise ModelFileError(
            model.path,
            f"manifest 'preprocess' of {model.name!r} has unknown keys {sorted(unknown)}; use {sorted(known)}",
        )
    values = dict(overrides)
    for key in ("mean", "std", "input_size"):
        if values.get(key) is not None:
            values[key] = tuple(values[key])
    return replace(defaults, **values)


def input_hw(model: LoadedModel, preprocess: Preprocess) -> tuple[int, int]:
    """(width, height) of the model's image input, from its shape or ``preprocess.input_size``."""
    shape = model.input_shape(0)
    if len(shape) != 4:
        raise ModelFileError(model.path, f"{model.name!r} input has shape {shape}, expected 4 axes (batch of images)")
    h, w = (shape[2], shape[3]) if preprocess.layout == "NCHW" else (shape[1], shape[2])
    if isinstance(h, int) and isinstance(w, int) and h > 0 and w > 0:
        return w, h
    if preprocess.input_size is None:
        raise ModelFileError(
            model.path,
            f"{model.name!r} has free image axes {shape}; set preprocess.input_size [width, height] in the manifest",
        )
    return preprocess.input_size
