"""Writes for teams and their memberships."""

from __future__ import annotations

from django.contrib.auth.models import User
from django.db import transaction

from accounts.models import Membership, Team


@transaction.atomic
def team_create(*, name: str, owner: User | None = None) -> Team:
    team = Team.objects.create(name=name)
    if owner is not None:
        Membership.objects.create(team=team, user=owner, role=Membership.Role.OWNER)
    return team


def membership_add(*, team: Team, user: User, role: str = Membership.Role.MEMBER) -> Membership:
    membership, _ = Membership.objects.get_or_create(team=team, user=user, defaults={"role": role})
    return membership
