"""The study's rates use the time the footage checks call usable (issue 20 item 3), against the database with known
windows: the coverage rule (covered while any recording camera is usable), the summary's hours and rate per hour,
the counts' observed seconds, and the conflicts inside excluded periods moved to "needs a look" and back."""

from __future__ import annotations

import pandas as pd
import pytest

from conflicts.footage_marks import FOOTAGE_REASON, conflicts_footage_apply, usable_counts
from conflicts.models import Conflict
from conflicts.rates import rated_rows
from conflicts.selectors import study_summary
from core.measures.conflicts_file import overlap_s, summarize
from core.measures.exposure import less_excluded, observed_s
from video_ingest.footage_coverage import ClipSpan, coverage_of, study_coverage
from video_ingest.footage_models import ClipCheck
from video_ingest.models import Clip

pytestmark = pytest.mark.django_db


def _window(start: float, end: float, *reasons: str) -> dict[str, object]:
    return {"start_s": start, "end_s": end, "usable": not reasons, "reasons": list(reasons)}


def _moved(*segments: tuple[int, bool]) -> dict[str, object]:
    """A stored motion result whose camera held each position ``(first frame, moved)`` in turn."""
    verdict = "moved_mid_clip" if len(segments) > 1 else "moved" if segments[0][1] else "still"
    return {"verdict": verdict, "shift_px": 4.2, "shift_m": 0.35,
            "segments": [{"first": first, "moved": moved} for first, moved in segments]}  # fmt: skip


def _clip(
    study,
    camera: str,
    start: float,
    seconds: float,
    windows: list[dict[str, object]] | None,
    motion: dict[str, object] | None = None,
) -> Clip:
    clip = Clip.objects.create(
        study=study,
        camera=study.site.cameras.get(name=camera),
        file=f"clips/{camera}-{start:.0f}.avi",
        original_name=f"{camera}.avi",
        size_bytes=1,
        start_offset_s=start,
        status=Clip.Status.VALID,
        fps=10.0,
        frame_count=int(seconds * 10),
        duration_s=seconds,
    )
    if windows is not None:
        ClipCheck.objects.create(clip=clip, state=ClipCheck.State.DONE, quality={"windows": windows}, motion=motion)
    return clip


def _conflict(study, t: float, key: str) -> Conflict:
    return Conflict.objects.create(
        study=study, conflict_id=key, t_min_ttc=t, x=0.0, y=0.0, conflict_type="crossing", first_id="1",
        second_id="2", first_class="car", second_class="pedestrian", severity="conflict", ttc=1.0,
    )  # fmt: skip


@pytest.fixture
def two_cameras(study):
    """cam1 records 0–2 h, dark 30–90 min; cam2 records 0–1 h, dark 50–60 min (study clock)."""
    _clip(study, "cam1", 0.0, 7200.0, [_window(0, 1800), _window(1800, 5400, "dark (mean luminance 12 of 255)"),
                                       _window(5400, 7200)])  # fmt: skip
    _clip(study, "cam2", 0.0, 3600.0, [_window(0, 3000), _window(3000, 3600, "dark (mean luminance 9 of 255)")])
    return study


def test_the_rule_covers_a_moment_while_any_recording_camera_is_usable() -> None:
    assert coverage_of([]).recorded_s == 0.0 and coverage_of([]).excluded == []
    still = coverage_of([ClipSpan("cam1", 0.0, 60.0)])
    assert (still.recorded_s, still.covered_s, still.excluded) == (60.0, 60.0, [])
    assert still.sentence() == "cover 60 s of 60 s"
    cover = coverage_of(
        [
            ClipSpan("cam1", 0.0, 7200.0, [(1800.0, 5400.0, ["dark"])]),
            ClipSpan("cam2", 0.0, 3600.0, [(3000.0, 3600.0, ["dark", "glare"])]),
            ClipSpan("cam3", 8000.0, 8600.0, [(8000.0, 8600.0, ["frozen picture"])]),  # alone, frozen throughout
        ]
    )
    assert (cover.recorded_s, cover.covered_s) == (7800.0, 4800.0)
    assert [(e.start_s, e.end_s) for e in cover.excluded] == [(3000.0, 3600.0), (3600.0, 5400.0), (8000.0, 8600.0)]
    assert cover.excluded[0].words == "3000–3600 s: cam1 dark; cam2 dark, glare"
    assert cover.excluded[0].why == "dark, glare" and cover.excluded[1].why == "dark"
    assert cover.reason_at(2000.0) is None and cover.reason_at(3599.0) == "dark, glare"
    assert cover.reason_at(9000) is None
    assert cover.sentence() == (
        "cover 80.0 min of 130.0 min (excluded: dark 40.0 min, glare 10.0 min, frozen picture 10.0 min)"
    )


def test_seconds_inside_excluded_periods_are_taken_off_each_interval() -> None:
    assert overlap_s(0.0, 60.0, []) == 0.0
    assert overlap_s(0.0, 60.0, [(10.0, 20.0), (15.0, 30.0), (50.0, 100.0), (-5.0, 2.0)]) == 32.0
    counts = pd.DataFrame({"interval_start": [0.0, 900.0, 1800.0], "interval_s": [900.0, 900.0, 600.0],
                           "approach": "N", "movement": "N through", "road_user_class": "car",
                           "count": [4, 5, 6]})  # fmt: skip
    assert less_excluded(counts, []) is counts
    usable = less_excluded(counts, [(600.0, 1200.0), (1900.0, 5000.0)])
    assert list(usable["interval_s"]) == [600.0, 600.0, 100.0] and list(usable["count"]) == [4, 5, 6]
    assert observed_s(usable) == 1300.0
    frame = pd.DataFrame({"t_min_ttc": [10.0], "conflict_type": ["crossing"], "severity": ["conflict"]})
    rows = summarize(frame, start=None, span_s=(0.0, 3600.0), excluded_s=[(0.0, 90.0), (1000.0, 1030.0)])
    assert rows.iloc[-1]["hours"] == pytest.approx((3600 - 120) / 3600)


def test_the_summary_rate_uses_the_covered_hours_and_leaves_out_the_conflicts_in_unusable_time(two_cameras) -> None:
    study = two_cameras
    coverage = study_coverage(study=study)
    assert (coverage.recorded_s, coverage.covered_s) == (7200.0, 4800.0)
    # One conflict while both cameras see (100 s), one while only cam2 sees (2000 s: cam1 is dark), one while both
    # are dark (3100 s), one while cam1 alone records, dark (4000 s), one after (6000 s).
    for t, key in ((100.0, "a"), (2000.0, "b"), (3100.0, "c"), (4000.0, "d"), (6000.0, "e")):
        _conflict(study, t, key)
    assert conflicts_footage_apply(study=study) == (2, 0)
    marked = {c.conflict_id: (c.listing, c.reason) for c in Conflict.objects.filter(study=study)}
    assert marked["c"] == (Conflict.Listing.NEEDS_LOOK, f"{FOOTAGE_REASON}dark")
    assert marked["d"] == (Conflict.Listing.NEEDS_LOOK, "footage not usable here: dark")
    assert {k for k, (listing, _) in marked.items() if listing == Conflict.Listing.CONFLICT} == {"a", "b", "e"}
    assert conflicts_footage_apply(study=study) == (0, 0), "idempotent"

    summary = study_summary(study=study, scope="all")
    everything = rated_rows(summary.by_period)[-1]
    assert (everything["day_type"], everything["total"]) == ("all", 3)
    assert everything["hours"] == pytest.approx(4800 / 3600)
    assert everything["per_hour"] == pytest.approx(3 / (4800 / 3600))  # 2.25 an hour, not 5 in 2 h = 2.5
    assert everything["observed"] == "1 h 20 min"

    counts = pd.DataFrame({"interval_start": [0.0, 3600.0], "interval_s": [3600.0, 3600.0], "approach": "N",
                           "movement": "N through", "road_user_class": "car", "count": [10, 20]})  # fmt: skip
    assert list(usable_counts(study=study, counts=counts)["interval_s"]) == [3000.0, 1800.0]


def test_a_later_check_that_finds_the_time_usable_puts_the_conflicts_back(two_cameras) -> None:
    study = two_cameras
    _conflict(study, 3100.0, "c")
    Conflict.objects.create(**{**Conflict.objects.values().get(conflict_id="c"), "id": None, "conflict_id": "n",
                               "listing": Conflict.Listing.NEEDS_LOOK, "reason": "bridged gap"})  # fmt: skip
    assert conflicts_footage_apply(study=study) == (1, 0)
    ClipCheck.objects.filter(clip__camera__name="cam2").update(quality={"windows": [_window(0, 3600)]})
    assert conflicts_footage_apply(study=study) == (0, 1)
    assert Conflict.objects.get(conflict_id="c").listing == Conflict.Listing.CONFLICT
    assert Conflict.objects.get(conflict_id="c").reason == ""
    kept = Conflict.objects.get(conflict_id="n")
    assert (kept.listing, kept.reason) == (Conflict.Listing.NEEDS_LOOK, "bridged gap"), "not the footage's mark"


def test_a_camera_that_moved_mid_clip_is_not_usable_from_its_move_on(study) -> None:
    # cam1 records 0–20 min and moved at frame 6000 (10 min in); cam2 records 0–15 min. Both pictures are usable.
    _clip(study, "cam1", 0.0, 1200.0, [_window(0, 1200)], motion=_moved((0, False), (6000, True)))
    _clip(study, "cam2", 0.0, 900.0, [_window(0, 900)], motion=_moved((0, False)))
    coverage = study_coverage(study=study)
    assert (coverage.recorded_s, coverage.covered_s) == (1200.0, 900.0), "600–900 s: cam2 still sees"
    assert [e.words for e in coverage.excluded] == ["900–1200 s: cam1 camera moved"]
    assert coverage.sentence() == "cover 15.0 min of 20.0 min (excluded: camera moved 5.0 min)"
    for t, key in ((100.0, "a"), (700.0, "b"), (1000.0, "c")):
        _conflict(study, t, key)
    assert conflicts_footage_apply(study=study) == (1, 0)
    c = Conflict.objects.get(conflict_id="c")
    assert (c.listing, c.reason) == (Conflict.Listing.NEEDS_LOOK, "footage not usable here: camera moved")
    everything = rated_rows(study_summary(study=study, scope="all").by_period)[-1]
    assert (everything["total"], everything["hours"]) == (2, pytest.approx(900 / 3600))
    counts = pd.DataFrame({"interval_start": [0.0, 600.0], "interval_s": [600.0, 600.0], "approach": "N",
                           "movement": "N through", "road_user_class": "car", "count": [3, 4]})  # fmt: skip
    assert list(usable_counts(study=study, counts=counts)["interval_s"]) == [600.0, 300.0]

    # A later check finds cam1 back where it was calibrated from frame 9500 (950 s): that time counts again.
    ClipCheck.objects.filter(clip__camera__name="cam1").update(motion=_moved((0, False), (6000, True), (9500, False)))
    coverage = study_coverage(study=study)
    assert coverage.spans == [(900.0, 950.0)] and coverage.covered_s == 1150.0
    assert conflicts_footage_apply(study=study) == (0, 1)
    assert Conflict.objects.get(conflict_id="c").listing == Conflict.Listing.CONFLICT


def test_a_camera_that_moved_and_a_dark_picture_overlap_once(study) -> None:
    # cam1 alone, moved for its whole clip and dark for its last minute: 2 min excluded, not 3.
    _clip(study, "cam1", 60.0, 120.0, [_window(0, 60), _window(60, 120, "dark (mean luminance 9 of 255)")],
          motion=_moved((0, True)))  # fmt: skip
    coverage = study_coverage(study=study)
    assert (coverage.recorded_s, coverage.covered_s) == (120.0, 0.0)
    assert coverage.spans == [(60.0, 120.0), (120.0, 180.0)]
    assert coverage.sentence() == "cover 0 s of 2.0 min (excluded: camera moved 2.0 min, dark 60 s)"
    assert coverage.reason_at(150.0) == "dark, camera moved"


def test_a_study_without_checks_keeps_every_hour(study) -> None:
    _clip(study, "cam1", 0.0, 600.0, None)  # not checked yet: counts as usable
    coverage = study_coverage(study=study)
    assert (coverage.recorded_s, coverage.covered_s, coverage.excluded) == (600.0, 600.0, [])
    _conflict(study, 10.0, "a")
    assert conflicts_footage_apply(study=study) == (0, 0)
    assert study_summary(study=study, scope="all").by_period[-1]["hours"] == pytest.approx(600 / 3600)


def test_the_site_tables_use_each_studys_covered_time(study) -> None:
    from conflicts.site_summaries import site_study_tables
    from jobs.models import Job
    from tests.counts_factory import analyse_demo_like

    assert analyse_demo_like(study, seconds=120.0).state == Job.State.SUCCEEDED
    (before,) = site_study_tables(site=study.site)
    assert before.observed_s == pytest.approx(120.0)
    _clip(study, "cam1", 0.0, 120.0, [_window(0, 90), _window(90, 120, "frozen picture (300 of 300 frames)")])
    (after,) = site_study_tables(site=study.site)
    assert after.observed_s == pytest.approx(90.0)
    assert observed_s(after.counts) == pytest.approx(observed_s(before.counts) - 30.0)
    # The same clip's picture usable, its camera moved at frame 600 (60 s): the site table loses 60–120 s instead.
    ClipCheck.objects.update(quality={"windows": [_window(0, 120)]}, motion=_moved((0, False), (600, True)))
    (moved,) = site_study_tables(site=study.site)
    assert moved.observed_s == pytest.approx(60.0)
