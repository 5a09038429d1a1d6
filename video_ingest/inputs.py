"""Checks of what people and scripts send: JSON bodies, numbers, names (issue 16, items 4, 10, 11).

Every refusal is a :class:`BadInput` with a sentence for the person; the API turns it into a 400
``{"error": ...}`` before anything is written.
"""

from __future__ import annotations

import math
import os
import unicodedata
from typing import Any

from calibration.limits import InputError, parse_json

#: JSON bodies of these endpoints are a few small fields; anything bigger is not from our page.
MAX_JSON_BYTES = 64 * 1024
#: The largest id or byte count a database's BigInteger column holds.
MAX_BIGINT = 2**63 - 1
#: Longest clip name kept (the extension is kept whole); Clip.original_name holds 300.
MAX_NAME_CHARS = 200
#: A clip's start offset on the study clock: recordings of a study fall within a week of its start.
MAX_OFFSET_S = 7 * 24 * 3600.0
#: A clip's clock drift, s/h (``Clip.clock_drift_s_per_h``): a camera clock off by a minute an hour (1.7 %) is not a
#: drifting clock but a wrong frame rate (NVR clocks drift seconds a day; the estimate finds a few s/h at most).
MAX_DRIFT_S_PER_H = 60.0


class BadInput(ValueError):
    """A request field that is missing, of the wrong type, or out of range."""


def json_object(body: bytes) -> dict[str, Any]:
    """The body parsed as one JSON object by the calibration's parser (UTF-8 and depth checked; an empty body is
    ``{}``); a body over :data:`MAX_JSON_BYTES` and anything but an object are refused. Numbers are left to each
    field's check (:func:`int_field`, :func:`finite_float`), which refuse NaN, Infinity and out-of-range values."""
    if len(body) > MAX_JSON_BYTES:
        raise BadInput(f"The request body is over {MAX_JSON_BYTES // 1024} KB; send only the fields asked for.")
    try:
        # numbers=False: the fields' own checks bound them (a clip's size is far above the calibration's 1e9).
        data = parse_json(body, "The request body", numbers=False)
    except InputError as exc:
        raise BadInput(exc.message) from None
    if not isinstance(data, dict):
        raise BadInput("Send a JSON object ({...}) with the fields named in the API.")
    return data


def int_field(data: dict[str, Any], key: str, *, minimum: int = 0, maximum: int = MAX_BIGINT) -> int:
    """``data[key]`` as a JSON integer (not a boolean, string or fraction) in ``[minimum, maximum]``."""
    value = data.get(key)
    if isinstance(value, bool) or not isinstance(value, int):
        raise BadInput(f"Give {key} as a whole number.")
    if not minimum <= value <= maximum:
        raise BadInput(f"{key} must be between {minimum} and {maximum}.")
    return value


def finite_float(value: object, label: str, *, limit: float) -> float:
    """``value`` as a finite number with ``abs(value) <= limit`` (strings such as "nan" or "inf" too)."""
    if isinstance(value, bool) or not isinstance(value, int | float | str):
        raise BadInput(f"Give {label} as a number.")
    try:
        number = float(value)
    except (ValueError, OverflowError):
        raise BadInput(f"Give {label} as a number.") from None
    if not math.isfinite(number):
        raise BadInput(f"{label} must be a finite number (not NaN or infinity).")
    if abs(number) > limit:
        raise BadInput(f"{label} must be between -{limit:g} and {limit:g}.")
    return number


def str_field(data: dict[str, Any], key: str, *, max_chars: int) -> str:
    """``data[key]`` as a string of at most ``max_chars`` characters (before any cleaning)."""
    value = data.get(key)
    if not isinstance(value, str):
        raise BadInput(f"Give {key} as a string.")
    if len(value) > max_chars:
        raise BadInput(f"{key} is longer than {max_chars} characters.")
    return value


def _printable(text: str) -> str:
    # Control, format (e.g. the right-to-left override that disguises extensions), surrogate and
    # line/paragraph separator characters have no place in a name shown on a page or in a header.
    return "".join(" " if unicodedata.category(c) in {"Cc", "Cf", "Cs", "Co", "Zl", "Zp"} else c for c in text)


def clean_display_name(name: str, *, fallback: str = "clip", max_chars: int = MAX_NAME_CHARS) -> str:
    """A file's base name fit to show and store: no folders, no control characters, at most ``max_chars``.

    A long name is shortened in its stem so that the extension (up to 16 characters) survives.
    """
    base = os.path.basename(name.replace("\\", "/"))
    cleaned = " ".join(_printable(base).split())
    if cleaned in {"", ".", ".."}:
        return fallback
    if len(cleaned) <= max_chars:
        return cleaned
    stem, ext = os.path.splitext(cleaned)
    if len(ext) > 16:
        stem, ext = cleaned, ""
    return stem[: max_chars - len(ext)].rstrip() + ext


def clean_text_line(text: str, label: str, *, max_chars: int) -> str:
    """A one-line name (a study's): trimmed, no control characters, at most ``max_chars``."""
    cleaned = " ".join(_printable(text).split())
    if len(cleaned) > max_chars:
        raise BadInput(f"{label} is {len(cleaned)} characters long; keep it to {max_chars}.")
    return cleaned
