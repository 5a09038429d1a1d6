"""An analysis job's progress: the weighted sum of its stages' progress, read live from their rows.

The analysis (``Job.Kind.ANALYZE_STUDY``) runs no code itself; its stage jobs report their own
progress. Its row's ``progress`` is written only when a stage ends, so the pages read it from the
stages instead (:func:`live_progress`): the bar moves while detection runs, rather than sitting at
0 % until the last clip is done (issue 17).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

from jobs.models import Job

#: Each stage's share of the analysis's bar. A stage not created yet counts as 0 % of its share; the
#: tracking of time chunks counts only for a recording long enough to have them.
STAGE_WEIGHTS = {
    Job.Kind.DETECT_CLIP: 0.68,
    Job.Kind.TRACK_STUDY: 0.07,
    Job.Kind.TRACK_CHUNK: 0.07,
    Job.Kind.CONFLICTS_STUDY: 0.08,
    Job.Kind.FOOTAGE_CHECK: 0.04,
    Job.Kind.EVIDENCE_STUDY: 0.06,
}


def stages_progress(children: Iterable[Job]) -> int:
    """Percent done of an analysis with these stage jobs: each stage's mean progress times its weight,
    over the weights of the stages it has (or will have)."""
    by_kind: dict[str, list[int]] = {}
    for child in children:
        percent = 100 if child.state == Job.State.SUCCEEDED else child.progress
        by_kind.setdefault(child.kind, []).append(percent)
    expected = [kind for kind in STAGE_WEIGHTS if kind != Job.Kind.TRACK_CHUNK or kind in by_kind]
    total = sum(STAGE_WEIGHTS[kind] for kind in expected)
    done = sum(STAGE_WEIGHTS[kind] * sum(by_kind[kind]) / len(by_kind[kind]) for kind in expected if kind in by_kind)
    return min(100, int(done / total))


def live_progress(jobs: Sequence[Job]) -> Sequence[Job]:
    """``jobs`` with each unfinished analysis's ``progress`` (in memory) computed from its stages; one query."""
    running = {job.pk: job for job in jobs if job.kind == Job.Kind.ANALYZE_STUDY and not job.is_finished}
    if not running:
        return jobs
    children: dict[int, list[Job]] = {pk: [] for pk in running}
    for child in Job.objects.filter(parent_id__in=list(running)).only("parent_id", "kind", "state", "progress"):
        assert child.parent_id is not None
        children[child.parent_id].append(child)
    for pk, job in running.items():
        job.progress = max(job.progress, stages_progress(children[pk]))
    return jobs
