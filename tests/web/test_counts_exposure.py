"""The counts page's conflicts per exposure and breakdowns (issue 18, items 2–3) through Django's test client:
the rates with hand-computed answers, the review scope (all but rejected by default), no rate below an hour,
the movement-pair table and its pair exposure, the type × severity table, the conflict diagram and the
time-of-day chart as figures, the two CSV downloads, and team-only access."""

from __future__ import annotations

import io
import re

import pandas as pd
import pytest
from django.core.files.base import ContentFile
from django.test import Client

from calibration.services import zone_save
from conflicts.models import Conflict, StudyResults
from core.measures.breakdowns import BREAKDOWN_COLUMNS
from core.measures.counts import USER_COLUMNS, count_table, write_counts
from core.measures.exposure import RATE_COLUMNS
from tests.counts_factory import analyse_demo_like
from tests.page_html import page_figure, table_rows
from tests.results_factory import build_results

pytestmark = pytest.mark.django_db

START = pd.Timestamp("2026-03-10T07:30:00").to_pydatetime()


def _store(study, rows: list[tuple[float, str, str, str]], span: tuple[float, float]) -> StudyResults:
    """build_results' study with its conflicts removed and a counts file of road users (t, approach, movement,
    class), as the measures stage writes it (ISO interval starts from the study's start)."""
    results = build_results(study)
    Conflict.objects.filter(study=study).delete()
    return _save_counts(results, rows, span)


def _save_counts(results: StudyResults, rows: list[tuple[float, str, str, str]], span) -> StudyResults:
    users = pd.DataFrame(
        [(k, c, "pedestrian" if c == "person" else "vehicle", t, a, m, "") for k, (t, a, m, c) in enumerate(rows)],
        columns=list(USER_COLUMNS),
    )
    buffer = io.StringIO()
    write_counts(count_table(users, span), buffer, start=START)
    results.counts_csv.save("counts.csv", ContentFile(buffer.getvalue().encode()), save=True)
    return results


def _conflict(study, n: int, t: float, kind: str, classes: tuple[str, str], movements: tuple[str, str], **extra):
    defaults = {"severity": "serious", "zone": "", "review_status": "unreviewed", "listing": "conflict"}
    return Conflict.objects.create(
        study=study, conflict_id=f"{n}-{n + 100}-{int(t * 10)}", t_min_ttc=t, x=10.0 + n, y=5.0, conflict_type=kind,
        first_id=str(n), second_id=str(n + 100), first_class=classes[0], second_class=classes[1],
        first_movement=movements[0], second_movement=movements[1], **{**defaults, **extra},
    )  # fmt: skip


#: An hour in four quarters: EB right 10 cars, then 390 EB through cars (400 entering), and 20 crossings of
#: "Crosswalk N" (the build_results site's crosswalk), all in the first quarter but the cars.
HOUR = (
    [(60.0, "EB", "right", "car")] * 10
    + [(900.0 + k, "EB", "through", "car") for k in range(390)]
    + [(100.0, "", "crosswalk:Crosswalk N:NB", "person")] * 20
)


def _hour_study(study) -> None:
    """The hour's counts and its conflicts: two EB right × Crosswalk N (one rejected), one rear-end, one that
    needs a look (never counted)."""
    _store(study, HOUR, (0.0, 3600.0))
    ped = ("person", "car")
    _conflict(study, 1, 120.0, "pedestrian", ped, ("walk NB", "EB right, lane 1"), zone="Crosswalk N")
    _conflict(study, 2, 130.0, "pedestrian", ped, ("walk NB", "EB right"), zone="Crosswalk N",
              severity="conflict", review_status="rejected")  # fmt: skip
    _conflict(study, 3, 1000.0, "rear_end", ("car", "car"), ("EB through", "EB through"), severity="conflict")
    _conflict(study, 4, 1100.0, "rear_end", ("car", "car"), ("EB through", "EB through"), listing="needs_look")


def test_an_hour_gives_conflicts_per_1000_entering_vehicles_and_crossing_pedestrians(member, study) -> None:
    _hour_study(study)
    html = member.get(f"/studies/{study.pk}/counts/").content.decode()
    rates = {r[0]: r[1:] for r in table_rows(html, "rates-table")}
    # All but rejected (the summary's default), the conflict list only: 2 of 400 entering vehicles = 5 per 1,000.
    assert rates["all conflicts"] == ["2", "400", "entering vehicles", "5.00"]
    assert rates["serious conflicts"] == ["1", "400", "entering vehicles", "2.50"]
    assert rates["pedestrian conflicts on the crosswalks"] == ["1", "20", "crossing pedestrians", "50.00"]
    assert 'id="rates-too-short"' not in html
    assert "2 conflicts: all conflicts but the rejected ones" in html
    pairs = table_rows(html, "pair-table")
    ped = next(r for r in pairs if r[2] == "Crosswalk N")
    # EB right × Crosswalk N: 10 turning × 20 crossing in the first quarter, none after: exposure 200.
    assert ped[:6] == ["vehicle–pedestrian", "EB right", "Crosswalk N", "1", "0", "1"]
    assert ped[6:] == ["10", "20", "200", "5.00"]
    assert ["rear-end", "EB through", "EB through", "0", "1", "1", "390", "390", "", ""] in pairs
    assert table_rows(html, "type-table") == [
        ["rear-end", "0", "1", "1"], ["vehicle–pedestrian", "1", "0", "1"], ["all types", "1", "1", "2"],
    ]  # fmt: skip


def test_the_scope_every_flagged_conflict_counts_the_rejected_one_too(member, study) -> None:
    _hour_study(study)
    html = member.get(f"/studies/{study.pk}/counts/?scope=all").content.decode()
    rates = {r[0]: r[1:] for r in table_rows(html, "rates-table")}
    assert rates["all conflicts"] == ["3", "400", "entering vehicles", "7.50"]
    ped = next(r for r in table_rows(html, "pair-table") if r[2] == "Crosswalk N")
    assert ped[5] == "2" and ped[-1] == "10.00"  # 2 / 200 × 1,000
    assert f'href="/studies/{study.pk}/conflict-breakdown.csv?scope=all"' in html
    confirmed = member.get(f"/studies/{study.pk}/counts/?scope=confirmed").content.decode()
    assert {r[0]: r[1] for r in table_rows(confirmed, "rates-table")}["all conflicts"] == "0"


def test_below_an_hour_the_page_shows_counts_and_exposure_and_says_why_there_is_no_rate(member, study) -> None:
    _store(study, HOUR[:10] + HOUR[-20:], (0.0, 600.0))  # ten minutes: 10 EB right cars, 20 crossings
    _conflict(study, 1, 120.0, "pedestrian", ("car", "person"), ("EB right", "walk SB"), zone="Crosswalk N")
    html = member.get(f"/studies/{study.pk}/counts/").content.decode()
    assert re.search(r'id="rates-too-short"><strong>No rates.</strong> 10 min observed: less than 1 hour', html)
    rates = {r[0]: r[1:] for r in table_rows(html, "rates-table")}
    assert rates["all conflicts"] == ["1", "10", "entering vehicles", "not given*"]
    ped = next(r for r in table_rows(html, "pair-table") if r[2] == "Crosswalk N")
    assert ped[6:] == ["10", "20", "200", "not given*"]  # the exposure, and no rate from it
    assert "per hour" not in re.search(r'id="conflict-rates".*?</section>', html, re.S).group(0)


def test_the_diagram_draws_each_pair_meeting_at_its_conflicts_and_the_chart_stacks_severities(member, study) -> None:
    _hour_study(study)
    html = member.get(f"/studies/{study.pk}/counts/?scope=all").content.decode()
    figure = page_figure(html, "fig-conflict-diagram")
    points = {
        (t["meta"]["movement_a"], t["meta"]["movement_b"]): t
        for t in figure["data"]
        if t.get("meta", {}).get("role") == "conflict-pair"
    }
    assert set(points) == {("EB right", "Crosswalk N"), ("EB through", "EB through")}
    ped = points[("EB right", "Crosswalk N")]
    assert ped["text"] == ["2"] and (ped["x"], ped["y"]) == ([11.5], [5.0])  # the mean of x = 11, 12
    arrows = [t for t in figure["data"] if t.get("meta", {}).get("role") == "conflict-arrow"]
    assert {(t["meta"]["movement_b"], t["meta"]["side"]) for t in arrows} >= {
        ("Crosswalk N", "a"),
        ("Crosswalk N", "b"),
    }
    assert figure["layout"]["images"], "on the site plan"
    chart = page_figure(html, "fig-time-of-day")
    assert chart["layout"]["barmode"] == "stack"
    assert [(t["name"], t["y"]) for t in chart["data"]] == [("serious", [1, 0, 0, 0]), ("conflict", [1, 1, 0, 0])]
    assert chart["data"][0]["x"] == ["07:30", "07:45", "08:00", "08:15"]


def test_no_conflict_in_the_selection_says_so(member, study) -> None:
    _store(study, HOUR, (0.0, 3600.0))
    html = member.get(f"/studies/{study.pk}/counts/").content.decode()
    assert {r[0]: r[1:] for r in table_rows(html, "rates-table")}["all conflicts"] == [
        "0",
        "400",
        "entering vehicles",
        "0.00",
    ]
    assert html.count("No conflict in this selection.") == 2  # the pairs and the diagram
    assert 'id="fig-conflict-diagram"' not in html
    assert table_rows(html, "type-table") == [["all types", "0", "0", "0"]]


def test_the_two_csvs_are_the_documented_columns_local_times_spreadsheet_safe(member, study) -> None:
    _hour_study(study)
    response = member.get(f"/studies/{study.pk}/conflict-breakdown.csv")
    assert response.status_code == 200 and response["Content-Type"].startswith("text/csv")
    assert response["Content-Disposition"] == 'attachment; filename="main-1st-tuesday-am-peak-conflict-breakdown.csv"'
    assert response.content.startswith(b"\xef\xbb\xbf")  # UTF-8's byte-order mark
    table = pd.read_csv(io.StringIO(response.content.decode("utf-8-sig")))
    assert list(table.columns) == list(BREAKDOWN_COLUMNS)
    assert table["interval_start"].tolist()[:2] == ["2026-03-10T07:30:00"] * 2  # two pairs in every quarter
    assert len(table) == 2 * 4
    first = table[(table["movement_b"] == "Crosswalk N")].iloc[0]
    assert (first["total"], first["volume_a"], first["volume_b"], first["pair_exposure"]) == (1, 10, 20, 200)
    rates = pd.read_csv(io.StringIO(member.get(f"/studies/{study.pk}/conflict-rates.csv").content.decode("utf-8-sig")))
    assert list(rates.columns) == list(RATE_COLUMNS)
    assert rates.set_index("measure").loc["all conflicts", "per_1000"] == 5.0


def test_a_hostile_crosswalk_name_opens_as_text_in_the_breakdown(member, study) -> None:
    _store(study, [(60.0, "EB", "right", "car"), (100.0, "", "crosswalk:=HYPERLINK(1):NB", "person")], (0.0, 900.0))
    zone_save(site=study.site, name="=HYPERLINK(1)", kind="crosswalk", polygon=[[0, 0], [3, 0], [3, 9], [0, 9]])
    _conflict(study, 1, 120.0, "pedestrian", ("person", "car"), ("walk NB", "EB right"), zone="=HYPERLINK(1)")
    text = member.get(f"/studies/{study.pk}/conflict-breakdown.csv").content.decode("utf-8-sig")
    assert ",'=HYPERLINK(1)," in text and ",=HYPERLINK" not in text
    rates = member.get(f"/studies/{study.pk}/conflict-rates.csv").content.decode("utf-8-sig")
    assert "pedestrian conflicts on =HYPERLINK(1)" in rates  # starts with "p": no formula, left as it is


def test_without_counts_the_csvs_are_404_and_outsiders_get_404(member, study, outsider, south_team) -> None:
    results = build_results(study)  # an analysis made before the counts
    for url in ("conflict-breakdown.csv", "conflict-rates.csv"):
        assert member.get(f"/studies/{study.pk}/{url}").status_code == 404
    _save_counts(results, HOUR[:3], (0.0, 900.0))
    intruder = Client()
    intruder.force_login(outsider)
    for url in ("conflict-breakdown.csv", "conflict-rates.csv"):
        assert member.get(f"/studies/{study.pk}/{url}").status_code == 200
        assert intruder.get(f"/studies/{study.pk}/{url}").status_code == 404
        assert Client().get(f"/studies/{study.pk}/{url}").status_code == 302


def test_the_demo_like_study_shows_its_pedestrian_pair_on_a_crosswalk(member, study) -> None:
    assert analyse_demo_like(study).state == "succeeded"
    html = member.get(f"/studies/{study.pk}/counts/").content.decode()
    assert "too short for a rate" in html  # two minutes
    pairs = table_rows(html, "pair-table")
    assert any(r[0] == "vehicle–pedestrian" and r[2].startswith("Crosswalk") for r in pairs)
    figure = page_figure(html, "fig-conflict-diagram")
    drawn = [t["meta"]["count"] for t in figure["data"] if t.get("meta", {}).get("role") == "conflict-pair"]
    assert sum(drawn) == sum(int(r[5]) for r in pairs)
