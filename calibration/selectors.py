"""Reads scoped to the user's teams: an outsider's lookups raise Http404, never 403."""

from __future__ import annotations

from django.contrib.auth.models import AnonymousUser, User
from django.db.models import Count, QuerySet
from django.shortcuts import get_object_or_404

from calibration.models import Camera, Site


def sites_visible_to(*, user: User | AnonymousUser) -> QuerySet[Site]:
    if not user.is_authenticated:
        return Site.objects.none()
    return Site.objects.filter(team__memberships__user=user).select_related("team")


def site_get(*, user: User | AnonymousUser, site_id: int) -> Site:
    return get_object_or_404(sites_visible_to(user=user), pk=site_id)


def site_list(*, user: User | AnonymousUser) -> QuerySet[Site]:
    return sites_visible_to(user=user).annotate(
        camera_count=Count("cameras", distinct=True), study_count=Count("studies", distinct=True)
    )


def camera_get(*, user: User | AnonymousUser, camera_id: int) -> Camera:
    return get_object_or_404(Camera.objects.filter(site__in=sites_visible_to(user=user)), pk=camera_id)
