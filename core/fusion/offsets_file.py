"""The offsets file of ``shared/design.md``: each camera's clock against a reference camera (JSON).

::

    {"reference": "cam1",
     "cameras": {"cam2": {"offset_s": 0.39, "drift_s_per_h": 0.0, "confidence": 0.97, "typed_offset_s": 0.40}}}

Per camera: ``offset_s`` its clip's start on the study clock as estimated from the data, seconds (``null``: no
estimate; ``reason`` then says why), ``drift_s_per_h`` its clock's drift as estimated, s per hour of recording
(the typed drift plus the one fitted; see ``core.fusion.stamps``), ``confidence`` in [0, 1], ``typed_offset_s``
the start offset that was typed (``null`` when unknown); optional ``typed_drift_s_per_h`` (the drift the clip's
frames were stamped with, default 0), ``reason`` (text) and ``pairs`` (road-user points the estimate rests on).
The reference camera may be listed too (its typed offset, confidence 1). Optional at the top: ``inputs``, the
fingerprint of what the estimate was made from (the app's stored copy). Defined here once:
:func:`offsets_from_dict` validates (every problem at once, each naming its place), :func:`offsets_to_dict` and
:func:`write_offsets` write what the reader reads back.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..problems import CoreError, Problem
from .clock_offsets import OffsetsEstimate

#: An offset or drift beyond this many seconds (a day) is not a clock offset.
MAX_SECONDS = 86_400.0
CAMERA_KEYS = ("offset_s", "drift_s_per_h", "confidence", "typed_offset_s", "typed_drift_s_per_h", "reason", "pairs")


class OffsetsFileError(CoreError):
    """An offsets file that cannot be used; one problem (code ``"offsets_file"``) per thing wrong."""


@dataclass(frozen=True)
class CameraClock:
    """One camera's entry (see the module docstring; seconds, s/h)."""

    offset_s: float | None
    drift_s_per_h: float = 0.0
    confidence: float = 0.0
    typed_offset_s: float | None = None
    reason: str = ""
    pairs: int | None = None
    typed_drift_s_per_h: float = 0.0

    @property
    def drift_correction_s_per_h(self) -> float:
        """``drift_s_per_h - typed_drift_s_per_h``: what the typed drift is off by, s/h (0 without an estimate)."""
        return 0.0 if self.offset_s is None else self.drift_s_per_h - self.typed_drift_s_per_h

    @property
    def correction_s(self) -> float | None:
        """``offset_s - typed_offset_s``: what the typed offset is off by (None when either is unknown)."""
        if self.offset_s is None or self.typed_offset_s is None:
            return None
        return self.offset_s - self.typed_offset_s


@dataclass(frozen=True)
class OffsetsFile:
    """The whole file: the reference camera's name and each camera's clock."""

    reference: str
    cameras: dict[str, CameraClock] = field(default_factory=dict)
    inputs: str = ""


def _number(value: Any, where: str, problems: list[Problem], *, nullable: bool, lo: float, hi: float) -> float | None:
    if value is None and nullable:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(float(value)):
        problems.append(Problem("offsets_file", f"{where}: expected a finite number{' or null' if nullable else ''}, "
                                f"got {json.dumps(value)[:40]}"))  # fmt: skip
        return None
    if not lo <= float(value) <= hi:
        problems.append(Problem("offsets_file", f"{where}: {value} is outside [{lo:g}, {hi:g}]"))
        return None
    return float(value)


def _camera(name: str, entry: Any, problems: list[Problem]) -> CameraClock | None:
    where = f"cameras.{name}"
    if not isinstance(entry, dict):
        problems.append(Problem("offsets_file", f"{where}: expected an object with offset_s, drift_s_per_h, "
                                "confidence and typed_offset_s"))  # fmt: skip
        return None
    before = len(problems)
    unknown = sorted(set(entry) - set(CAMERA_KEYS))
    if unknown:
        problems.append(Problem("offsets_file", f"{where}: unknown key(s) {', '.join(unknown)}; the keys are "
                                f"{', '.join(CAMERA_KEYS)}"))  # fmt: skip
    if "offset_s" not in entry:
        problems.append(Problem("offsets_file", f"{where}.offset_s: missing (null when there is no estimate)"))
    offset = _number(entry.get("offset_s"), f"{where}.offset_s", problems, nullable=True, lo=-MAX_SECONDS,
                     hi=MAX_SECONDS)  # fmt: skip
    drift = _number(entry.get("drift_s_per_h", 0.0), f"{where}.drift_s_per_h", problems, nullable=False,
                    lo=-MAX_SECONDS, hi=MAX_SECONDS)  # fmt: skip
    confidence = _number(entry.get("confidence", 0.0), f"{where}.confidence", problems, nullable=False, lo=0.0,
                         hi=1.0)  # fmt: skip
    typed = _number(entry.get("typed_offset_s"), f"{where}.typed_offset_s", problems, nullable=True,
                    lo=-MAX_SECONDS, hi=MAX_SECONDS)  # fmt: skip
    typed_drift = _number(entry.get("typed_drift_s_per_h", 0.0), f"{where}.typed_drift_s_per_h", problems,
                          nullable=False, lo=-MAX_SECONDS, hi=MAX_SECONDS)  # fmt: skip
    reason = entry.get("reason", "")
    if not isinstance(reason, str):
        problems.append(Problem("offsets_file", f"{where}.reason: expected text"))
    pairs = entry.get("pairs")
    if pairs is not None and (isinstance(pairs, bool) or not isinstance(pairs, int) or pairs < 0):
        problems.append(Problem("offsets_file", f"{where}.pairs: expected a whole number >= 0"))
    if len(problems) > before:
        return None
    return CameraClock(offset, drift or 0.0, confidence or 0.0, typed, str(reason), pairs, typed_drift or 0.0)


def offsets_from_dict(data: Any) -> OffsetsFile:
    """The parsed and checked offsets file.

    Raises:
        OffsetsFileError: listing every problem, each with its place (``cameras.cam2.confidence: ...``).
    """
    if not isinstance(data, dict):
        raise OffsetsFileError([Problem("offsets_file", 'an offsets file is a JSON object: {"reference": "cam1", '
                                        '"cameras": {...}}')])  # fmt: skip
    problems: list[Problem] = []
    unknown = sorted(set(data) - {"reference", "cameras", "inputs"})
    if unknown:
        problems.append(Problem("offsets_file", f"unknown key(s) {', '.join(unknown)}; the keys are reference, "
                                "cameras and inputs"))  # fmt: skip
    reference = data.get("reference")
    if not isinstance(reference, str) or not reference.strip():
        problems.append(Problem("offsets_file", "reference: expected the reference camera's name"))
    inputs = data.get("inputs", "")
    if not isinstance(inputs, str):
        problems.append(Problem("offsets_file", "inputs: expected text"))
    cameras = data.get("cameras")
    parsed: dict[str, CameraClock] = {}
    if not isinstance(cameras, dict):
        problems.append(Problem("offsets_file", "cameras: expected an object, one entry per camera name"))
    else:
        for name, entry in cameras.items():
            clock = _camera(str(name), entry, problems)
            if clock is not None:
                parsed[str(name)] = clock
    if problems:
        raise OffsetsFileError(problems)
    return OffsetsFile(str(reference), parsed, str(inputs))


def offsets_to_dict(doc: OffsetsFile) -> dict[str, Any]:
    """The JSON object of ``doc`` (numbers rounded to 0.1 ms, confidence to 0.001)."""

    def entry(clock: CameraClock) -> dict[str, Any]:
        out: dict[str, Any] = {
            "offset_s": None if clock.offset_s is None else round(clock.offset_s, 4),
            "drift_s_per_h": round(clock.drift_s_per_h, 4),
            "confidence": round(min(max(clock.confidence, 0.0), 1.0), 3),
            "typed_offset_s": None if clock.typed_offset_s is None else round(clock.typed_offset_s, 4),
        }
        if clock.typed_drift_s_per_h:  # only when typed: files of clips without a drift read as before
            out["typed_drift_s_per_h"] = round(clock.typed_drift_s_per_h, 4)
        if clock.reason:
            out["reason"] = clock.reason
        if clock.pairs is not None:
            out["pairs"] = int(clock.pairs)
        return out

    data: dict[str, Any] = {"reference": doc.reference, "cameras": {n: entry(c) for n, c in doc.cameras.items()}}
    if doc.inputs:
        data["inputs"] = doc.inputs
    return data


def read_offsets(path: Path | str) -> OffsetsFile:
    """Read and check an offsets file.

    Raises:
        OffsetsFileError: the file is missing, not JSON, or not an offsets file (naming the file).
    """
    try:
        data = json.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError) as exc:
        raise OffsetsFileError([Problem("offsets_file", f"{path}: cannot be read ({exc})")]) from exc
    except (json.JSONDecodeError, RecursionError) as exc:
        raise OffsetsFileError([Problem("offsets_file", f"{path}: not JSON ({exc})")]) from exc
    try:
        return offsets_from_dict(data)
    except OffsetsFileError as exc:
        raise OffsetsFileError([Problem(p.code, f"{path}: {p.message}") for p in exc.problems]) from exc


def write_offsets(path: Path | str, doc: OffsetsFile) -> None:
    """Write ``doc`` as JSON (checked first by reading back its own dict: an invalid entry is refused)."""
    data = offsets_to_dict(doc)
    offsets_from_dict(data)
    Path(path).write_text(json.dumps(data, indent=1) + "\n", encoding="utf-8")


def offsets_document(
    estimate: OffsetsEstimate,
    typed: Mapping[str, float | None],
    *,
    inputs: str = "",
    typed_drift: Mapping[str, float] | None = None,
) -> OffsetsFile:
    """The offsets file of an estimate: each camera's ``offset_s = typed + shift`` (null when either is unknown) and
    ``drift_s_per_h = typed_drift + fitted drift`` (``typed_drift``: s/h the frames were stamped with, default 0;
    the estimate ran on those stamps, so its drift is a correction of them), the reference listed with its typed
    offset and drift and confidence 1."""
    drifts = typed_drift or {}
    cameras: dict[str, CameraClock] = {}
    if estimate.reference:
        ref_typed = typed.get(estimate.reference)
        ref_drift = float(drifts.get(estimate.reference, 0.0))
        cameras[estimate.reference] = CameraClock(ref_typed, ref_drift, 1.0, ref_typed, "the reference camera", None,
                                                  ref_drift)  # fmt: skip
    for name, cam in estimate.cameras.items():
        t = typed.get(name)
        own = float(drifts.get(name, 0.0))
        offset = None if cam.shift_s is None or t is None else t + cam.shift_s
        reason = "its typed offset is unknown" if t is None and cam.shift_s is not None else cam.reason
        cameras[name] = CameraClock(offset, own + cam.drift_s_per_h, cam.confidence, t, reason, cam.pairs, own)
    return OffsetsFile(estimate.reference, cameras, inputs)
