"""Reads that decide what a user may see. Every page and API goes through these."""

from __future__ import annotations

from django.contrib.auth.models import AnonymousUser, User
from django.core.exceptions import PermissionDenied
from django.db.models import QuerySet
from django.http import HttpRequest

from accounts.models import DisplaySettings, Team
from accounts.units import DEFAULT_SPEED_UNIT, SpeedUnit, speed_unit


def teams_of(*, user: User | AnonymousUser) -> QuerySet[Team]:
    if not user.is_authenticated:
        return Team.objects.none()
    return Team.objects.filter(memberships__user=user)


def signed_in_user(request: HttpRequest) -> User:
    """The request's user; every view sits behind the login middleware, so it is a real User."""
    user = request.user
    if not isinstance(user, User):
        raise PermissionDenied("Log in first.")
    return user


def speed_unit_of(*, user: User | AnonymousUser) -> SpeedUnit:
    """The unit ``user`` reads speeds in (m/s for anonymous or a user who never chose)."""
    if not user.is_authenticated:
        return DEFAULT_SPEED_UNIT
    found = DisplaySettings.objects.filter(user=user).values_list("speed_unit", flat=True).first()
    return speed_unit(found)


def request_speed_unit(request: HttpRequest) -> SpeedUnit:
    """The request's user's speed unit, read once per request (a page writes many speeds)."""
    cached = getattr(request, "_speed_unit", None)
    if isinstance(cached, SpeedUnit):
        return cached
    found = speed_unit_of(user=request.user)
    request._speed_unit = found  # type: ignore[attr-defined]
    return found
