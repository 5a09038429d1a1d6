"""``{{ text|css_string }}``: text a person typed (a site or study name) as the inside of a CSS string.

The printed report's running header is a CSS ``@page`` margin box (``content: "…"``), written in a ``<style>``
of the page. Every character but letters, digits and spaces becomes a CSS escape (``"<"`` → ``\\3c ``), so no
name can end the string, the rule or the ``<style>`` element, and HTML escaping has nothing left to change.

Each escape ends with one space, which CSS reads as the escape's end and drops: without it, the space after
an escaped character ("Main & 1st", "confirmed, 0 rejected") would be taken as that terminator and vanish
from the printed header, and a letter a–f or a digit after it would be read as more of the code point.
"""

from __future__ import annotations

from django import template
from django.utils.safestring import SafeString, mark_safe

register = template.Library()


@register.filter
def css_string(value: object) -> SafeString:
    text = " ".join(str(value).split())  # no line breaks in a running header
    return mark_safe("".join(c if (c.isascii() and c.isalnum()) or c == " " else f"\\{ord(c):x} " for c in text))
