"""The pedestrians' behaviour results of an analysis, kept by the safety-measures stage so pages only read them.

After the conflicts and counts (:mod:`worker.stages.measures`), from the same trajectories: the study's
crossings (``conflicts.crossing_services.store_study_crossings``, a ``StudyCrossings`` row) and its activity
summary (``conflicts.activity_files.store_study_activity``, an ``.npz`` results file). Both are computed from
the trajectories the stage has already read, so they cost no second reading of the file (seconds for an
hour-long study, which the first page view used to pay). When the stage finds nothing changed it only fills in
what is missing (a study analysed before these were kept). A failure here does not fail the analysis: the
conflicts stand, the stage's message says what was not kept, and the pages build it from the stored
trajectories as they did before (saying so).
"""

from __future__ import annotations

import logging

from conflicts.activity_files import activity_kept, store_study_activity, study_activity
from conflicts.crossing_services import load_study_crossings, store_study_crossings
from conflicts.models import StudyResults
from conflicts.results_files import ResultsFileError
from core.measures import Trajectories, TrajectoryError
from video_ingest.models import Study

log = logging.getLogger(__name__)
#: What can go wrong computing or storing them (a bad zone, a storage error); anything else is a bug.
_PROBLEMS = (ResultsFileError, TrajectoryError, ValueError, OSError)


def keep_behaviour(*, study: Study, results: StudyResults, trajectories: Trajectories) -> str:
    """Compute and keep the crossings and the activity summary of ``trajectories`` (the study's current
    trajectories file, read by the stage; ``results`` saved already, so the summary's key is final).

    Returns:
        The stage message's addition: "" when both were kept, else what was not and why.
    """
    problems = []
    try:
        store_study_crossings(study=study, results=results, trajectories=trajectories)
    except _PROBLEMS as exc:
        log.warning("crossings of study %s not kept", study.pk, exc_info=True)
        problems.append(f"crossings not kept ({exc})")
    try:
        store_study_activity(results=results, trajectories=trajectories)
    except _PROBLEMS as exc:
        log.warning("activity summary of study %s not kept", study.pk, exc_info=True)
        problems.append(f"activity map not kept ({exc})")
    return "; " + "; ".join(problems) if problems else ""


def fill_in_behaviour(*, study: Study, results: StudyResults) -> str:
    """Keep whichever of the two is missing for the current analysis (an unchanged re-run of a study analysed
    before they were kept), from the stored trajectories; nothing is read when both are kept."""
    problems = []
    try:
        load_study_crossings(study=study)  # builds and keeps them only when none is kept for these tracks and zones
    except _PROBLEMS as exc:
        problems.append(f"crossings not kept ({exc})")
    if not activity_kept(results=results):
        try:
            study_activity(results=results)
        except _PROBLEMS as exc:
            problems.append(f"activity map not kept ({exc})")
    return "; " + "; ".join(problems) if problems else ""
