"""The one place a :class:`calibration.limits.InputError` becomes a Django ``ValidationError`` (limits itself
stays free of Django: the site-file parser and the commands use it too)."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

from django.core.exceptions import ValidationError

from calibration.limits import InputError


@contextmanager
def as_validation_error(*, field: str | None = None, prefix: str = "") -> Iterator[None]:
    """``with as_validation_error(): ...``: an ``InputError`` raised inside is raised again as a
    ``ValidationError`` with its message (on ``field`` when given; after ``prefix`` and a space when given)."""
    try:
        yield
    except InputError as exc:
        message = f"{prefix} {exc.message}" if prefix else exc.message
        raise ValidationError({field: message} if field else message) from exc
