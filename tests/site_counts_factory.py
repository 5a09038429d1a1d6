"""Studies of one site with hand-made counts and conflicts, for the site-level counts tests.

``counted_study`` makes a study whose results hold a counts file written as the measures stage writes it (the
road users ``(t, approach, movement, class)`` counted by ``core.measures.counts.count_table`` over ``span``,
ISO interval starts from the study's start) and, unless ``summary=False`` (an analysis made before the
summaries), its stored summary as the stage stores it in the same transaction. ``add_conflict`` adds one row of
the conflict list.
"""

from __future__ import annotations

import datetime as dt
import io

import pandas as pd
from django.core.files.base import ContentFile

from calibration.services import zone_save
from conflicts.models import Conflict, StudyResults
from conflicts.results_files import results_files_swap
from conflicts.site_summaries import summary_store
from core.measures.counts import USER_COLUMNS, count_table, write_counts
from video_ingest.services import study_create

Road = tuple[float, str, str, str]


def crosswalk_site(site) -> None:
    """Give ``site`` the crosswalk zone the factories' pedestrians cross (``Crosswalk N``)."""
    zone_save(site=site, name="Crosswalk N", kind="crosswalk", polygon=[[0, 0], [10, 0], [10, 3], [0, 3]])


def counts_of(rows: list[Road], span: tuple[float, float]) -> pd.DataFrame:
    """The counts table (seconds) of road users ``(t, approach, movement, class)`` over ``span``."""
    users = pd.DataFrame(
        [(k, c, "pedestrian" if c == "person" else "vehicle", t, a, m, "") for k, (t, a, m, c) in enumerate(rows)],
        columns=list(USER_COLUMNS),
    )
    return count_table(users, span)


def counts_text(table: pd.DataFrame, study) -> str:
    buffer = io.StringIO()
    write_counts(table, buffer, start=dt.datetime.combine(study.recorded_on, study.start_time))
    return buffer.getvalue()


def counted_study(
    site,
    owner,
    name: str,
    day: dt.date,
    rows: list[Road],
    span: tuple[float, float],
    *,
    summary: bool = True,
    start: dt.time = dt.time(7, 0),
):
    """A study of ``site`` recorded on ``day`` at ``start`` whose analysis counted ``rows`` over ``span`` (s)."""
    study = study_create(site=site, name=name, recorded_on=day, start_time=start, created_by=owner)
    results = StudyResults.objects.create(study=study, tracking_fingerprint="t")
    table = counts_of(rows, span)
    results.trajectories.save("trajectories.csv", ContentFile(b"track_id,t\n"), save=False)
    with results_files_swap(results=results, files={"counts_csv": ("counts.csv", counts_text(table, study))}):
        if summary:
            summary_store(study=study, counts=table, counts_file=results.counts_csv.name)
    return study


def add_conflict(study, n: int, t: float, kind: str, classes: tuple[str, str], movements: tuple[str, str], **extra):
    defaults = {"severity": "serious", "zone": "", "review_status": "unreviewed", "listing": "conflict"}
    return Conflict.objects.create(
        study=study, conflict_id=f"{n}-{n + 100}-{int(t * 10)}", t_min_ttc=t, x=10.0 + n, y=5.0, conflict_type=kind,
        first_id=str(n), second_id=str(n + 100), first_class=classes[0], second_class=classes[1],
        first_movement=movements[0], second_movement=movements[1], **{**defaults, **extra},
    )  # fmt: skip


PED = ("person", "car")
#: Study A, one hour: 40 EB through cars and 10 crossings of Crosswalk N in the first quarter; three conflicts
#: (two EB through × Crosswalk N, one serious; one rear-end) and one that needs a look.
HOUR_A = [(100.0 + k, "EB", "through", "car") for k in range(40)] + [
    (200.0, "", "crosswalk:Crosswalk N:NB", "person")
] * 10
#: Study B, half an hour: 20 EB through cars (one truck among them) and 10 crossings, all in the first quarter.
HALF_B = (
    [(50.0 + k, "EB", "through", "car") for k in range(19)]
    + [(90.0, "EB", "through", "truck")]
    + [(60.0, "", "crosswalk:Crosswalk N:SB", "person")] * 10
)


def two_studies(site, owner):
    """The site's studies A (1 h) and B (30 min) and their conflicts (module constants); (A, B)."""
    crosswalk_site(site)
    a = counted_study(site, owner, "A Tuesday", dt.date(2026, 3, 10), HOUR_A, (0.0, 3600.0))
    b = counted_study(site, owner, "B Wednesday", dt.date(2026, 3, 11), HALF_B, (0.0, 1800.0))
    add_conflict(a, 1, 300.0, "pedestrian", PED, ("walk NB", "EB through"), zone="Crosswalk N")
    add_conflict(a, 2, 310.0, "pedestrian", PED, ("walk NB", "EB through, lane 1"), zone="Crosswalk N",
                 severity="conflict")  # fmt: skip
    add_conflict(a, 3, 1000.0, "rear_end", ("car", "car"), ("EB through", "EB through"), severity="conflict")
    add_conflict(a, 4, 1100.0, "rear_end", ("car", "car"), ("EB through", "EB through"), listing="needs_look")
    add_conflict(b, 5, 70.0, "pedestrian", PED, ("walk SB", "EB through"), zone="Crosswalk N")
    return a, b
