"""Speeds in the reader's unit (accounts/units.py): ``{% speed value %}`` writes a number of m/s converted and
rounded (``–`` when missing), ``{% speed_unit %}`` the unit's label, ``{% speed_unit_control %}`` the form that
changes it. The numbers stored, the files and the CSVs stay in m/s; only what a page writes changes."""

from __future__ import annotations

from typing import Any

from django import template
from django.template.defaultfilters import floatformat

from accounts.selectors import request_speed_unit
from accounts.units import DEFAULT_SPEED_UNIT, SPEED_UNITS, SpeedUnit

register = template.Library()


def unit_of(context: template.Context) -> SpeedUnit:
    request = context.get("request")
    return DEFAULT_SPEED_UNIT if request is None else request_speed_unit(request)


@register.simple_tag(takes_context=True)
def speed(context: template.Context, value: Any, digits: int = 1) -> str:
    """``value`` (m/s, or None) in the reader's unit with ``digits`` decimals, or ``–``."""
    try:
        converted = unit_of(context).of(None if value in (None, "") else float(value))
    except (TypeError, ValueError):
        converted = None
    return "–" if converted is None else str(floatformat(converted, digits))


@register.simple_tag(takes_context=True)
def speed_unit(context: template.Context) -> str:
    """The label of the reader's speed unit (``km/h``)."""
    return unit_of(context).label


@register.inclusion_tag("accounts/_speed_unit.html", takes_context=True)
def speed_unit_control(context: template.Context) -> dict[str, Any]:
    """A small form (POST, CSRF) that changes the reader's unit and comes back to this page."""
    request = context.get("request")
    return {
        "units": list(SPEED_UNITS.values()),
        "current": unit_of(context).key,
        "next": request.get_full_path() if request is not None else "",
        "csrf_token": context.get("csrf_token"),
    }
