"""Template tags of the calibration pages: the site page's checklist (its view is in ``video_ingest``, an app
above this one, so the checklist is computed here rather than passed in by that view)."""

from __future__ import annotations

from django import template

from calibration.checklist import CameraChecklist, site_checklists
from calibration.models import Site
from calibration.plan_view import PlanView, plan_view

register = template.Library()


@register.simple_tag
def calibration_checklists(site: Site) -> list[CameraChecklist]:
    """``{% calibration_checklists site as checklists %}``: one checklist per camera of ``site``."""
    return site_checklists(site=site)


@register.simple_tag
def site_plan_view(site: Site) -> PlanView:
    """``{% site_plan_view site as view %}``: how the site's plan is turned when shown, and where north is."""
    return plan_view(site)
