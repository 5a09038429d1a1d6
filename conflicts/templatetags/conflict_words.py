"""Template filters that say a conflict's codes in words (``{{ code|type_words }}``: ``head_on`` → ``head-on``)."""

from __future__ import annotations

from django import template

from conflicts.models import type_words as _type_words

register = template.Library()


@register.filter
def type_words(kind: object) -> str:
    """A conflict type code in an engineer's words (CSV exports keep the codes)."""
    return _type_words(str(kind or ""))
