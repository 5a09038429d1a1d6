"""Conflicts found while no camera had a usable picture go to "needs a look" (issue 20 item 3).

The rates leave out the periods the footage checks exclude (``video_ingest.footage_coverage``); a conflict inside
one would count in a rate whose hours do not hold its time, and its picture is dark, glared or frozen, so it is
not to be trusted without a look either. It is therefore moved from the conflict table (``listing`` conflict) to
the needs-a-look list with the reason ``footage not usable here: dark`` — still listed, in no rate — and moved back
when a later check (or a later analysis) says its time is covered. Its review, if any, is kept.

The time of a conflict is its minimum-TTC instant (``t_min_ttc``, the study clock), the time the rates bin it by.
Run by the footage-check job after its checks (``worker.tasks.footage_check``); idempotent.
"""

from __future__ import annotations

import pandas as pd
from django.db import transaction

from conflicts.models import Conflict
from core.measures.exposure import less_excluded
from video_ingest.footage_coverage import study_coverage
from video_ingest.models import Study

#: How the reason of a conflict moved here starts: the marks this module owns (and may undo).
FOOTAGE_REASON = "footage not usable here: "


@transaction.atomic
def conflicts_footage_apply(*, study: Study) -> tuple[int, int]:
    """Move the study's conflicts inside excluded periods to needs a look, and those this module moved earlier
    whose time is covered now back to the conflict table; (moved, restored)."""
    coverage = study_coverage(study=study)
    moved = restored = 0
    for conflict in Conflict.objects.select_for_update().filter(study=study, listing=Conflict.Listing.CONFLICT):
        why = coverage.reason_at(float(conflict.t_min_ttc))
        if why is not None:
            Conflict.objects.filter(pk=conflict.pk).update(
                listing=Conflict.Listing.NEEDS_LOOK, reason=f"{FOOTAGE_REASON}{why}"
            )
            moved += 1
    for conflict in Conflict.objects.select_for_update().filter(
        study=study, listing=Conflict.Listing.NEEDS_LOOK, reason__startswith=FOOTAGE_REASON
    ):
        why = coverage.reason_at(float(conflict.t_min_ttc))
        if why is None:
            Conflict.objects.filter(pk=conflict.pk).update(listing=Conflict.Listing.CONFLICT, reason="")
            restored += 1
        elif conflict.reason != f"{FOOTAGE_REASON}{why}":
            Conflict.objects.filter(pk=conflict.pk).update(reason=f"{FOOTAGE_REASON}{why}")
    return moved, restored


def excluded_spans(*, study: Study) -> list[tuple[float, float]]:
    """The study's periods (study clock, s) the rates leave out: ``video_ingest.footage_coverage``'s excluded ones."""
    return study_coverage(study=study).spans


def usable_counts(*, study: Study, counts: pd.DataFrame) -> pd.DataFrame:
    """The study's counts table with each interval's observed seconds less its excluded time
    (``core.measures.exposure.less_excluded``): the counts page's and its downloads' rates per hour use it."""
    return less_excluded(counts, excluded_spans(study=study))
