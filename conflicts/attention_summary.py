"""Per crosswalk, how many pedestrians of the study's pedestrian conflicts looked toward the vehicle before
stepping out (``conflicts.attention_figures.conflict_attention`` on each; grouped by the conflict's zone)."""

from __future__ import annotations

from dataclasses import dataclass

from conflicts.attention_figures import conflict_attention
from conflicts.models import Conflict, StudyResults
from conflicts.results_files import trajectory_store
from video_ingest.models import Study

#: A study with more pedestrian conflicts than this is summarised over its first ones (the page says so).
MAX_CONFLICTS = 500


@dataclass(frozen=True)
class CrosswalkAttention:
    """One row: ``zone`` (a crosswalk, or "" elsewhere), conflicts and how their pedestrians behaved."""

    zone: str
    conflicts: int
    looked: int
    did_not_look: int
    unknown: int
    risk: int

    @property
    def looked_share(self) -> float | None:
        """Looked / (looked + did not look); None when no pedestrian's orientation is known."""
        known = self.looked + self.did_not_look
        return self.looked / known if known else None

    @property
    def sentence(self) -> str:
        share = self.looked_share
        return "orientation unknown" if share is None else f"looked before stepping out: {share:.0%}"


def crosswalk_attention(*, study: Study, results: StudyResults | None) -> tuple[list[CrosswalkAttention], int]:
    """The rows (crosswalks by name, then the rest) and how many pedestrian conflicts were left out."""
    store = trajectory_store(results=results)
    if store is None:
        return [], 0
    conflicts = Conflict.objects.filter(study=study, conflict_type="pedestrian", listing=Conflict.Listing.CONFLICT)
    total = conflicts.count()
    tally: dict[str, list[int]] = {}
    for c in conflicts.order_by("t_min_ttc")[:MAX_CONFLICTS]:
        view = conflict_attention(store, c.first_id, c.second_id, c.t_min_ttc)
        row = tally.setdefault(c.zone, [0, 0, 0, 0, 0])
        row[0] += 1
        if view is None or view.sentence.startswith("orientation unknown") or view.sentence.startswith("did not enter"):
            row[3] += 1
        elif view.sentence.startswith("looked"):
            row[1] += 1
        else:
            row[2] += 1
        row[4] += int(view is not None and view.level == "Risk")
    rows = [CrosswalkAttention(z, *v) for z, v in sorted(tally.items(), key=lambda kv: (kv[0] == "", kv[0]))]
    return rows, max(0, total - MAX_CONFLICTS)
