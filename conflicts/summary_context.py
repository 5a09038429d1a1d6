"""What the summary page, the report and the summary CSV add to the counts: rates by the rule of
:mod:`conflicts.rates`, the review's progress, and the words for the selection (scope)."""

from __future__ import annotations

from typing import Any

from django.db.models import Count, Q

from conflicts.models import Conflict
from conflicts.rates import MIN_RATE_HOURS, RATE_WITHHELD, ReviewProgress, rated_rows
from conflicts.selectors import SCOPES, StudySummary
from video_ingest.models import Study

#: The report's selection unless the reader asks for another: what an engineer has confirmed.
REPORT_SCOPE = "confirmed"

#: How each selection is named on the report and the summary, so a reader knows what the numbers include.
SCOPE_WORDS = {
    "confirmed": "confirmed conflicts only",
    "not_rejected": "all conflicts but the rejected ones, including those not reviewed yet",
    "all": "every flagged conflict, including rejected ones and those not reviewed yet",
}


def review_progress(*, study: Study) -> ReviewProgress:
    counts = Conflict.objects.filter(study=study, listing=Conflict.Listing.CONFLICT).aggregate(
        total=Count("id"),
        confirmed=Count("id", filter=Q(review_status=Conflict.Review.CONFIRMED)),
        rejected=Count("id", filter=Q(review_status=Conflict.Review.REJECTED)),
    )
    return ReviewProgress(counts["total"], counts["confirmed"], counts["rejected"])


def summary_extras(*, study: Study, summary: StudySummary, scope: str) -> dict[str, Any]:
    """The template's rated rows, the note on withheld rates, the review's progress and the scope's words."""
    rows = rated_rows(summary.by_period)
    progress = review_progress(study=study)
    return {
        "period_rows": rows,
        "rates_withheld": any(r["withheld"] for r in rows),
        "rate_rule": RATE_WITHHELD,
        "min_rate_hours": MIN_RATE_HOURS,
        "progress": progress,
        "scope_words": SCOPE_WORDS.get(scope, SCOPES.get(scope, scope)),
        "includes_unreviewed": scope != "confirmed" and progress.unreviewed > 0,
    }
