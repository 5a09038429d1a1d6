"""Limits on what one request or one site file may carry, and the checks that enforce them (pure).

Every calibration input (the workbench's JSON APIs, the site form, the intrinsics form, the
site-file import and the commands that read site files) goes through these, so one place says how
much a request may ask of the server and what a name or a number may be:

* **Counts.** The fits grow with the number of pairs (RANSAC, the DLT, the pose), and polygons are
  tested point by polygon edge, so each list is capped well above what a person clicks: a
  carefully calibrated camera has 10–50 pairs, a zone 4–20 vertices.
* **Numbers** are JSON numbers (or, where a form field sends text, text of one) that are finite
  and at most :data:`MAX_ABS_NUMBER` in size: NaN, Infinity, ``"nan"``, ``"inf"`` and ``1e400``
  are refused with the place they were found (``pairs[3].image[0]``).
* **JSON** is at most :data:`MAX_JSON_DEPTH` levels deep (the deepest legitimate value, a
  region's polygon inside a camera inside a site file, is 6).
* **Names** (sites, cameras, zones, regions) are at most :data:`MAX_NAME_CHARS` characters and
  hold no control characters: a line break in a name breaks the headers and the pages it is
  written into, and a NUL is refused by PostgreSQL.

A check that fails raises :class:`InputError`, whose message says what and where; the services
turn it into a ``ValidationError`` (a 400 or a form error) before anything is saved
(:func:`calibration.input_errors.as_validation_error`; this module stays free of Django).
"""

from __future__ import annotations

import json
import math
import numbers
import unicodedata
from typing import Any

#: Point pairs per camera (a region's pairs are some of its camera's, so this caps regions too).
MAX_PAIRS = 500
#: Homography regions per camera.
MAX_REGIONS = 20
#: Regions of interest per camera.
MAX_ROIS = 20
#: Vertices of one polygon: a zone, a region of interest or a homography region.
MAX_POLYGON_POINTS = 200
#: Zones per site.
MAX_ZONES = 200
#: Cameras per site (the site form and a site file).
MAX_CAMERAS = 50
#: Straight lines traced for one plumb-line fit, and points on one line.
MAX_PLUMB_LINES = 50
MAX_LINE_POINTS = 500
#: Largest magnitude of any number: plan metres in any projected grid are under 2e7, pixels under 1e5.
MAX_ABS_NUMBER = 1e9
#: Deepest nesting of a JSON body or site file.
MAX_JSON_DEPTH = 12
#: Longest site, camera or zone name: the camera and zone name columns hold 100 characters, and one
#: limit for every name keeps the messages alike.
MAX_NAME_CHARS = 100
#: Largest site file accepted for import (one at every cap above is about 2 MB).
MAX_SITE_FILE_BYTES = 5 * 1024 * 1024


class InputError(ValueError):
    """Input that cannot be used; ``message`` says what was wrong and where."""

    def __init__(self, message: str) -> None:
        super().__init__(message)
        self.message = message


def _where(path: str, root: str) -> str:
    return path or root


def check_json_tree(data: Any, root: str = "The body", *, numbers: bool = True) -> None:
    """Refuse JSON nested deeper than :data:`MAX_JSON_DEPTH`, and (with ``numbers``) numbers that are not
    finite or larger than :data:`MAX_ABS_NUMBER`.

    Iterative (a deep value cannot exhaust the stack); the message names the first bad place, as
    ``cameras[0].K[1][2]`` (``root`` names the whole value).
    """
    stack: list[tuple[Any, str, int]] = [(data, "", 0)]
    while stack:
        value, path, depth = stack.pop()
        if isinstance(value, (dict, list)):
            if depth >= MAX_JSON_DEPTH:
                raise InputError(f"{_where(path, root)}: nested deeper than {MAX_JSON_DEPTH} levels.")
            if isinstance(value, dict):
                children = [(v, f"{path}.{k}" if path else str(k)) for k, v in value.items()]
            else:
                children = [(v, f"{path}[{i}]") for i, v in enumerate(value)]
            stack.extend((child, where, depth + 1) for child, where in reversed(children))
        elif isinstance(value, bool) or value is None or isinstance(value, str):
            continue
        elif numbers and isinstance(value, (int, float)):
            _check_number(value, _where(path, root))


def _check_number(value: Any, where: str) -> float:
    try:
        number = float(value)
    except OverflowError:
        raise InputError(f"{where}: the number is too large (at most {MAX_ABS_NUMBER:g}).") from None
    if not math.isfinite(number):
        raise InputError(f"{where}: not a finite number (NaN, Infinity and values beyond 1e308 are refused).")
    if abs(number) > MAX_ABS_NUMBER:
        raise InputError(f"{where}: the number {number:g} is too large (at most {MAX_ABS_NUMBER:g}).")
    return number


def parse_json(raw: bytes | str, root: str = "The body", *, numbers: bool = True) -> Any:
    """Parse JSON text and check it with :func:`check_json_tree`; an :class:`InputError` for anything else.

    Empty text is an empty object (a POST without a body changes nothing). ``numbers=False`` leaves the
    numbers to a later check that knows better where they are (the site file's).
    """
    if isinstance(raw, bytes):
        try:
            raw = raw.decode("utf-8")
        except UnicodeDecodeError:
            raise InputError(f"{root} is not UTF-8 text.") from None
    if not raw.strip():
        return {}
    try:
        data = json.loads(raw)
    except RecursionError:
        raise InputError(f"{root}: nested deeper than {MAX_JSON_DEPTH} levels.") from None
    except ValueError as exc:  # JSONDecodeError, and integers of thousands of digits
        raise InputError(f"{root} is not valid JSON ({exc}).") from None
    check_json_tree(data, root, numbers=numbers)
    return data


def number(value: Any, where: str, *, text: bool = False) -> float:
    """``value`` as a finite float of at most :data:`MAX_ABS_NUMBER`; ``text`` also accepts a numeric string
    (what a form's input sends). Booleans, null, lists and ``"nan"``/``"inf"`` are refused."""
    if isinstance(value, str) and text:
        try:
            parsed = float(value.strip())
        except ValueError:
            raise InputError(f"{where}: {value[:40]!r} is not a number.") from None
        return _check_number(parsed, where)
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise InputError(f"{where}: give a number, not {_kind(value)}.")
    return _check_number(value, where)


def optional_number(value: Any, where: str) -> float | None:
    """Like :func:`number` with ``text``, but null or empty text is None (a field left empty)."""
    if value is None or (isinstance(value, str) and not value.strip()):
        return None
    return number(value, where, text=True)


def point(value: Any, where: str) -> list[float]:
    """``[x, y]``: a list of two finite numbers."""
    if not isinstance(value, (list, tuple)) or len(value) != 2:
        raise InputError(f"{where}: give a point as [x, y], not {_kind(value)}.")
    return [number(value[0], f"{where}[0]"), number(value[1], f"{where}[1]")]


def points(value: Any, where: str, *, at_least: int = 0, at_most: int = MAX_POLYGON_POINTS) -> list[list[float]]:
    """A list of ``[x, y]`` points, between ``at_least`` and ``at_most`` of them."""
    items = items_of(value, where, at_most=at_most, what="points")
    if len(items) < at_least:
        raise InputError(f"{where}: at least {at_least} [x, y] points are needed, got {len(items)}.")
    return [point(p, f"{where}[{i}]") for i, p in enumerate(items)]


def items_of(value: Any, where: str, *, at_most: int, what: str = "items") -> list[Any]:
    """``value`` as a list of at most ``at_most`` entries (a 400 naming the cap beyond it)."""
    if not isinstance(value, (list, tuple)):
        raise InputError(f"{where}: send a list of {what}, not {_kind(value)}.")
    if len(value) > at_most:
        raise InputError(f"{where}: at most {at_most} {what} are accepted, got {len(value)}.")
    return list(value)


def name(value: Any, what: str, *, at_most: int = MAX_NAME_CHARS) -> str:
    """A name with its outer spaces stripped: text, at most ``at_most`` characters, no control characters
    (line breaks, tabs, NUL...). Empty is allowed here; the caller says whether a name is required."""
    if not isinstance(value, str):
        raise InputError(f"{what} must be text, not {_kind(value)}.")
    text = value.strip()
    problem = name_problem(text, at_most=at_most)
    if problem:
        raise InputError(f"{what} {problem}.")
    return text


def name_problem(text: str, *, at_most: int = MAX_NAME_CHARS) -> str:
    """Why ``text`` cannot be a name ("is at most 100 characters..."), or "" when it can."""
    if len(text) > at_most:
        return f"is at most {at_most} characters long (this one has {len(text)})"
    if any(unicodedata.category(c) == "Cc" for c in text):
        return "holds a control character (a line break, tab or NUL); write it on one line"
    return ""


def shown(value: Any, at_most: int = 40) -> str:
    """``repr(value)`` cut to ``at_most`` characters, for messages that quote what was sent."""
    text = repr(value)
    return text if len(text) <= at_most else text[: at_most - 1] + "…"


def _kind(value: Any) -> str:
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "true/false"
    if isinstance(value, str):
        return "text"
    if isinstance(value, (int, float)):
        return "a number"
    if isinstance(value, dict):
        return "an object"
    if isinstance(value, (list, tuple)):
        return f"a list of {len(value)}"
    return type(value).__name__
