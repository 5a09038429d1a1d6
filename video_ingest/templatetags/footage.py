"""``{% footage_section study %}``: the study page's footage checks (``templates/video_ingest/_footage.html``);
``{% footage_coverage study %}``: the line the counts, summary and conflicts pages give of the time they cover."""

from __future__ import annotations

from typing import Any

import plotly
from django import template

from video_ingest.footage import study_footage, timeline_figure
from video_ingest.footage_coverage import study_checked, study_coverage
from video_ingest.models import Study

register = template.Library()


@register.inclusion_tag("video_ingest/_footage_section.html", takes_context=True)
def footage_section(context: dict[str, Any], study: Study) -> dict[str, Any]:
    footage = study_footage(study=study)
    return {
        "study": study,
        "footage": footage,
        "figure": timeline_figure(footage) if footage.timeline else None,
        "covered_min": footage.covered_s / 60,
        "recorded_min": footage.recorded_s / 60,
        "plotly_version": plotly.__version__,
        "csrf_token": context.get("csrf_token"),
        "request": context.get("request"),
    }


@register.inclusion_tag("video_ingest/_footage_coverage.html")
def footage_coverage(study: Study) -> dict[str, Any]:
    """ "Footage checks: these counts and conflicts cover X of Y minutes (excluded: dark 3.0 min)"; nothing
    before the study's first finished check."""
    return {"study": study, "coverage": study_coverage(study=study) if study_checked(study=study) else None}
