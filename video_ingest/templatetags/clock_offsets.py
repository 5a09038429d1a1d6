"""``{% study_offsets study as panel %}``: the study page's clock-offsets panel (``video_ingest.clock_offsets``).

A tag, so that the study page's partial brings its own data and the page's view stays as it is; the study is
the one the view already looked up for the user (the tag adds no access of its own)."""

from __future__ import annotations

from django import template

from video_ingest.clock_offsets import OffsetsPanel, offsets_panel
from video_ingest.models import Study

register = template.Library()


@register.simple_tag
def study_offsets(study: Study) -> OffsetsPanel | None:
    return offsets_panel(study=study)
