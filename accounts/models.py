"""Teams own sites; a user sees only the sites of the teams they belong to."""

from __future__ import annotations

from django.conf import settings
from django.db import models

from accounts.units import DEFAULT_SPEED_UNIT, SPEED_UNITS


class Team(models.Model):
    name = models.CharField(max_length=200, unique=True)
    members = models.ManyToManyField(settings.AUTH_USER_MODEL, through="Membership", related_name="teams")
    created_at = models.DateTimeField(auto_now_add=True)

    class Meta:
        ordering = ["name"]

    def __str__(self) -> str:
        return self.name


class Membership(models.Model):
    class Role(models.TextChoices):
        OWNER = "owner", "Owner"
        MEMBER = "member", "Member"

    team = models.ForeignKey(Team, on_delete=models.CASCADE, related_name="memberships")
    user = models.ForeignKey(settings.AUTH_USER_MODEL, on_delete=models.CASCADE, related_name="memberships")
    role = models.CharField(max_length=10, choices=Role.choices, default=Role.MEMBER)
    joined_at = models.DateTimeField(auto_now_add=True)

    class Meta:
        constraints = [models.UniqueConstraint(fields=["team", "user"], name="one_membership_per_team")]

    def __str__(self) -> str:
        return f"{self.user} in {self.team} ({self.role})"


class LoginFailure(models.Model):
    """One failed log-in, kept for the throttle's window (accounts/throttle.py)."""

    username = models.CharField(max_length=150, db_index=True)
    address = models.CharField(max_length=45, db_index=True, blank=True)
    at = models.DateTimeField(db_index=True)

    def __str__(self) -> str:
        return f"{self.username} from {self.address or '?'} at {self.at:%Y-%m-%d %H:%M:%S}"


class DisplaySettings(models.Model):
    """How one user reads the pages: the unit of speeds (accounts/units.py). A user without a row reads m/s."""

    user = models.OneToOneField(
        settings.AUTH_USER_MODEL, on_delete=models.CASCADE, primary_key=True, related_name="display_settings"
    )
    speed_unit = models.CharField(
        max_length=8, default=DEFAULT_SPEED_UNIT.key, choices=[(u.key, u.label) for u in SPEED_UNITS.values()]
    )

    def __str__(self) -> str:
        return f"{self.user}: speeds in {self.get_speed_unit_display()}"
