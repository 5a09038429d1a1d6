"""The counts page and its two downloads through Django's test client: the table, the peak hour or why there is
none, the unassigned share, the CSV layouts, team-only access, and an analysis made before the counts."""

from __future__ import annotations

import csv
import io
import json
import re

import pandas as pd
import pytest
from django.core.files.base import ContentFile
from django.test import Client

from conflicts.models import StudyResults
from core.measures.counts import COUNT_COLUMNS, USER_COLUMNS, count_table, write_counts
from tests.counts_factory import analyse_demo_like
from tests.results_factory import build_results

pytestmark = pytest.mark.django_db

START = pd.Timestamp("2026-03-10T07:30:00").to_pydatetime()


def _users(rows: list[tuple[float, str, str, str]]) -> pd.DataFrame:
    """Counted road users (``core.measures.counts.road_users``' frame) from (t, approach, movement, class)."""
    return pd.DataFrame(
        [
            (k, cls, "pedestrian" if cls == "person" else "vehicle", t, a, m, "")
            for k, (t, a, m, cls) in enumerate(rows)
        ],
        columns=list(USER_COLUMNS),
    )


def _store_counts(study, users: pd.DataFrame, span: tuple[float, float]) -> StudyResults:
    """A counts file as the stage writes it (ISO interval starts from the study's start), on build_results'."""
    results = build_results(study)
    buffer = io.StringIO()
    write_counts(count_table(users, span), buffer, start=START)
    results.counts_csv.save("counts.csv", ContentFile(buffer.getvalue().encode()), save=True)
    return results


#: Two hours: EB through 10, 20, 30, 40 cars in the quarters from 07:45 (peak hour 07:45–08:45, PHF 0.625),
#: two EB trucks before, one car whose movement is unknown at 09:10, and crossings of "=Crosswalk N" (a hostile name).
HOUR_ROWS = (
    [(900.0 * (k + 1) + 1.0, "EB", "through", "car") for k, n in enumerate((10, 20, 30, 40)) for _ in range(n)]
    + [(10.0, "EB", "through", "truck"), (20.0, "EB", "through", "truck"), (6000.0, "NB", "unassigned", "car")]
    + [(100.0, "", "crosswalk:=Crosswalk N:EB", "person")] * 3
    + [(200.0, "", "crosswalk:=Crosswalk N:unassigned", "person")]
)


def _cells(html: str, table_id: str) -> list[list[str]]:
    body = re.search(rf'<table[^>]*id="{table_id}".*?<tbody>(.*?)</tbody>', html, re.S).group(1)
    return [re.findall(r"<td[^>]*>(.*?)</td>", row, re.S) for row in re.findall(r"<tr[^>]*>(.*?)</tr>", body, re.S)]


def test_the_page_shows_the_table_the_peak_hour_with_its_phf_and_the_unassigned_share(member, study) -> None:
    _store_counts(study, _users(HOUR_ROWS), (0.0, 7200.0))
    response = member.get(f"/studies/{study.pk}/counts/")
    assert response.status_code == 200
    html = response.content.decode()
    assert 'id="tab-counts"' in html and 'aria-current="page">Counts' in html
    assert re.search(
        r"Peak hour <strong>07:45–08:45</strong>: 100 motor vehicles.*PHF</abbr> <strong>0.62</strong>", html, re.S
    )
    rows = _cells(html, "vehicle-table")
    headers = re.findall(r"<th(?: [^>]*)?>(.*?)</th>", re.search(r'id="vehicle-table".*?</thead>', html, re.S).group(0))
    quarters = ["07:30", "07:45", "08:00", "08:15", "08:30", "08:45", "09:00", "09:15"]
    assert headers == ["Approach", "Movement", "Class", *quarters, "Total", "Peak hour"]
    by_series = {tuple(r[:3]): r[3:] for r in rows}
    assert by_series[("EB", "through", "car")] == ["0", "10", "20", "30", "40", "0", "0", "0", "100", "100"]
    assert by_series[("EB", "through", "truck")] == ["2", "0", "0", "0", "0", "0", "0", "0", "2", "0"]
    assert by_series[("", "all", "motor vehicles")][-2:] == ["103", "100"]
    assert "Unassigned: 1 of 103 vehicles and cyclists (1.0 %)" in html
    peds = _cells(html, "pedestrian-table")
    assert peds[0][:2] == ["=Crosswalk N", "EB"] and peds[0][-2] == "3"
    assert peds[1][:2] == ["=Crosswalk N", "unassigned"]
    assert "4 pedestrian crossings, 1 with no direction" in html
    # The diagram goes as JSON for results.js (no inline script): an arrow per movement, per crossing direction.
    figure = json.loads(
        re.search(r'<script id="fig-counts" type="application/json">(.*?)</script>', html, re.S).group(1)
    )
    arrows = {
        (t["meta"]["approach"], t["meta"]["movement"]): t
        for t in figure["data"]
        if t.get("meta", {}).get("role") == "count-movement"
    }
    assert set(arrows) == {("EB", "through"), ("NB", "unassigned")}
    assert "".join(arrows[("EB", "through")]["text"]) == "102"
    assert arrows[("EB", "through")]["line"]["width"] > arrows[("NB", "unassigned")]["line"]["width"]


def test_less_than_an_hour_says_so_instead_of_a_peak_hour(member, study) -> None:
    _store_counts(study, _users(HOUR_ROWS[:5]), (850.0, 1500.0))
    html = member.get(f"/studies/{study.pk}/counts/").content.decode()
    assert "No peak hour" in html and "less than an hour" in html
    assert "07:30 *" in html and "07:45 *" in html  # intervals cut by the study's start and end are marked


def test_the_counts_csv_is_the_design_layout_spreadsheet_safe(member, study) -> None:
    _store_counts(study, _users(HOUR_ROWS), (0.0, 7200.0))
    response = member.get(f"/studies/{study.pk}/counts.csv")
    assert response.status_code == 200 and response["Content-Type"].startswith("text/csv")
    assert response["Content-Disposition"] == 'attachment; filename="main-1st-tuesday-am-peak-counts.csv"'
    assert response.content.startswith(b"\xef\xbb\xbf")  # UTF-8's byte-order mark, as every CSV the app serves
    table = pd.read_csv(io.StringIO(response.content.decode("utf-8-sig")), keep_default_na=False)
    assert list(table.columns) == list(COUNT_COLUMNS)
    assert table["interval_start"].iloc[0] == "2026-03-10T07:30:00"
    assert "crosswalk:=Crosswalk N:EB" in set(table["movement"])  # starts with "c": not a formula, left as it is
    assert table["count"].sum() == len(HOUR_ROWS)


def test_the_summary_sheet_has_a_bom_a_row_per_series_a_column_per_interval_and_the_peak_hour(member, study) -> None:
    _store_counts(study, _users(HOUR_ROWS), (0.0, 7200.0))
    response = member.get(f"/studies/{study.pk}/counts-summary.csv")
    assert response.status_code == 200
    text = response.content.decode("utf-8")
    assert text.startswith("\ufeff")
    rows = list(csv.reader(io.StringIO(text[1:])))
    assert rows[0][:4] == ["approach", "movement", "class", "2026-03-10 07:30"]
    assert rows[0][-2:] == ["total", "peak hour 07:45–08:45 (PHF 0.62)"]
    assert len(rows[0]) == 3 + 8 + 2
    series = {tuple(r[:3]): r[3:] for r in rows[1:]}
    assert series[("EB", "through", "car")] == ["0", "10", "20", "30", "40", "0", "0", "0", "100", "100"]
    assert ("", "crosswalk:=Crosswalk N:EB", "person") in series


def test_a_hostile_approach_name_opens_as_text_in_both_downloads(member, study) -> None:
    _store_counts(study, _users([(5.0, "=HYPERLINK(1)", "through", "car")]), (0.0, 900.0))
    counts = member.get(f"/studies/{study.pk}/counts.csv").content.decode("utf-8-sig")
    summary = member.get(f"/studies/{study.pk}/counts-summary.csv").content.decode("utf-8-sig")
    assert "'=HYPERLINK(1)" in counts and "'=HYPERLINK(1)" in summary
    assert ",=HYPERLINK" not in counts and ",=HYPERLINK" not in summary


def test_an_analysis_made_before_the_counts_says_to_run_it_again(member, study) -> None:
    build_results(study)  # an analysis of the version before the counts: no counts file
    response = member.get(f"/studies/{study.pk}/counts/")
    assert response.status_code == 200
    html = response.content.decode()
    assert 'id="counts-missing"' in html and "re-run the analysis to get counts" in html
    assert "vendor/plotly.min.js" not in html  # nothing to draw
    for download in ("counts.csv", "counts-summary.csv"):
        assert member.get(f"/studies/{study.pk}/{download}").status_code == 404


def test_outsiders_get_404_and_anonymous_the_log_in(study, outsider, south_team) -> None:
    _store_counts(study, _users(HOUR_ROWS[:3]), (0.0, 900.0))
    intruder = Client()
    intruder.force_login(outsider)
    for url in ("counts/", "counts.csv", "counts-summary.csv"):
        assert intruder.get(f"/studies/{study.pk}/{url}").status_code == 404
        assert Client().get(f"/studies/{study.pk}/{url}").status_code == 302


def test_the_demo_like_study_counts_every_approach_on_its_plan(member, study) -> None:
    assert analyse_demo_like(study).state == "succeeded"
    html = member.get(f"/studies/{study.pk}/counts/").content.decode()
    figure = json.loads(
        re.search(r'<script id="fig-counts" type="application/json">(.*?)</script>', html, re.S).group(1)
    )
    arrows = [t["meta"] for t in figure["data"] if t.get("meta", {}).get("role") == "count-movement"]
    assert {m["approach"] for m in arrows} == {"EB", "NB", "WB", "SB"}
    assert any(t.get("meta", {}).get("role") == "count-crossing" for t in figure["data"])
    assert figure["layout"]["images"], "on the site plan"
    assert {r[0] for r in _cells(html, "vehicle-table")} >= {"EB", "NB", "WB", "SB"}
