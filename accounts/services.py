"""Writes for teams and their memberships."""

from __future__ import annotations

from django.contrib.auth.models import User
from django.db import transaction

from accounts.models import DisplaySettings, Membership, Team
from accounts.units import SPEED_UNITS


@transaction.atomic
def team_create(*, name: str, owner: User | None = None) -> Team:
    team = Team.objects.create(name=name)
    if owner is not None:
        Membership.objects.create(team=team, user=owner, role=Membership.Role.OWNER)
    return team


def membership_add(*, team: Team, user: User, role: str = Membership.Role.MEMBER) -> Membership:
    membership, _ = Membership.objects.get_or_create(team=team, user=user, defaults={"role": role})
    return membership


def speed_unit_set(*, user: User, unit: str) -> DisplaySettings:
    """Keep ``unit`` (a key of :data:`accounts.units.SPEED_UNITS`) as the unit ``user`` reads speeds in.

    Raises ``ValueError`` for a unit that is not one of them (a page's control can only send those)."""
    if unit not in SPEED_UNITS:
        raise ValueError(f"Speeds can be shown in {', '.join(u.label for u in SPEED_UNITS.values())}.")
    found, _ = DisplaySettings.objects.update_or_create(user=user, defaults={"speed_unit": unit})
    return found
