"""The site's conflicts and entering vehicles by local clock time of day over its studies (issue 18, items 3 and
5) through Django's test client: studies of two days at 07:00 added up per clock interval, a study that starts
at 16:10 placed by its intervals' middles and named, the 15 / 30 / 60-minute choice, the rate rule per clock
interval, the chart as a figure, the review scope, the CSV, and team-only access — all hand-computed."""

from __future__ import annotations

import csv
import datetime as dt
import io
import re

import pytest
from django.test import Client

from conflicts.site_time_of_day import TIME_OF_DAY_CSV_COLUMNS
from core.spreadsheet import BOM
from tests.page_html import page_figure, table_rows
from tests.site_counts_factory import HOUR_A, add_conflict, counted_study, two_studies

pytestmark = pytest.mark.django_db


def _three_studies(site, owner):
    """A (Tuesday 07:00, 1 h) and B (Wednesday 07:00, 30 min) of the factory, and C: Thursday 16:10, an hour of
    A's road users (40 cars and 10 crossings in its first quarter) and one rear-end at 1,000 s (its second
    quarter, 16:25–16:40)."""
    a, b = two_studies(site, owner)
    c = counted_study(site, owner, "C Thursday", dt.date(2026, 3, 12), HOUR_A, (0.0, 3600.0), start=dt.time(16, 10))
    add_conflict(c, 9, 1000.0, "rear_end", ("car", "car"), ("EB through", "EB through"), severity="conflict")
    return a, b, c


def test_quarters_of_the_local_clock_add_up_the_studies_of_every_day(member, site, owner) -> None:
    _three_studies(site, owner)
    html = member.get(f"/sites/{site.pk}/counts/").content.decode()
    rows = table_rows(html, "site-time-of-day-table")
    # 07:00: A's and B's first quarters — 2 serious (A 300 s, B 70 s) and 1 (A 310 s), 40 + 20 entering vehicles,
    # 10 + 10 crossings; 30 min filmed, too short for a rate. 07:15: both second quarters, A's rear-end at 1,000 s.
    assert rows[0] == ["07:00–07:15", "2", "30 min", "2", "1", "3", "60", "20", "not given*"]
    assert rows[1] == ["07:15–07:30", "2", "30 min", "0", "1", "1", "0", "0", "not given*"]
    assert [r[:3] for r in rows[2:4]] == [["07:30–07:45", "1", "15 min"], ["07:45–08:00", "1", "15 min"]]
    # C, 16:10: its quarters' middles are 16:17:30, 16:32:30, 16:47:30, 17:02:30.
    assert [r[0] for r in rows[4:]] == ["16:15–16:30", "16:30–16:45", "16:45–17:00", "17:00–17:15"]
    assert rows[4][5:8] == ["0", "40", "10"] and rows[5][5] == "1"
    assert "C Thursday starts off the quarter-hour" in html
    assert "local clock at the site" in html
    figure = page_figure(html, "fig-site-time-of-day")
    bars = {t["name"]: t for t in figure["data"]}
    assert set(bars) == {"serious", "conflict", "entering vehicles"}
    # One category per quarter from 07:00 to 17:00 (41), those no study filmed without a bar.
    labels = bars["serious"]["x"]
    assert labels[0] == "07:00" and labels[-1] == "17:00" and len(labels) == 41
    assert bars["serious"]["y"][:2] == [2, 0] and bars["serious"]["y"][labels.index("12:00")] is None
    assert bars["entering vehicles"]["yaxis"] == "y2" and bars["entering vehicles"]["y"][0] == 60
    assert figure["layout"]["barmode"] == "stack"
    # One grey band over the quarters no study filmed, 08:00 to 16:00 (categories 4 to 36).
    assert [(b["x0"], b["x1"]) for b in figure["layout"]["shapes"]] == [(3.5, 36.5)]


def test_an_hour_of_the_clock_gives_a_rate_and_the_choice_is_kept(member, site, owner) -> None:
    _three_studies(site, owner)
    html = member.get(f"/sites/{site.pk}/counts/?interval=60&scope=not_rejected").content.decode()
    rows = table_rows(html, "site-time-of-day-table")
    # 07:00–08:00: A's hour and B's half hour (1 h 30 min filmed): 4 conflicts over 60 vehicles = 66.67.
    assert rows[0] == ["07:00–08:00", "2", "1 h 30 min", "2", "2", "4", "60", "20", "66.67"]
    assert rows[1][:3] == ["16:00–17:00", "1", "45 min"] and rows[1][-1] == "not given*"
    assert rows[2][:3] == ["17:00–18:00", "1", "15 min"]
    assert '<option value="60" selected>' in html and 'name="interval" value="60"' in html
    assert "interval=60" in re.search(r'id="download-site-time-of-day" href="([^"]+)"', html).group(1)
    # Anything but 15, 30 or 60 is 15.
    html = member.get(f"/sites/{site.pk}/counts/?interval=20").content.decode()
    assert table_rows(html, "site-time-of-day-table")[0][0] == "07:00–07:15"


def test_the_review_scope_applies_to_the_time_of_day(member, site, owner) -> None:
    _three_studies(site, owner)
    html = member.get(f"/sites/{site.pk}/counts/?scope=confirmed&interval=30").content.decode()
    rows = table_rows(html, "site-time-of-day-table")
    assert [r[5] for r in rows] == ["0"] * len(rows) and rows[0][6] == "60"


def test_the_time_of_day_csv(member, site, owner) -> None:
    _three_studies(site, owner)
    response = member.get(f"/sites/{site.pk}/time-of-day.csv?interval=60")
    assert response.status_code == 200 and response["Content-Type"].startswith("text/csv")
    assert 'filename="main-1st-time-of-day-60min.csv"' in response["Content-Disposition"]
    text = response.content.decode("utf-8")
    assert text.startswith(BOM)
    rows = list(csv.DictReader(io.StringIO(text.removeprefix(BOM))))
    assert list(rows[0]) == list(TIME_OF_DAY_CSV_COLUMNS)
    assert rows[0] == {
        "clock_start": "07:00:00", "interval_s": "3600.000", "studies": "2", "observed_s": "5400.000",
        "serious": "2", "conflict": "2", "total": "4", "entering_vehicles": "60", "crossing_pedestrians": "20",
        "conflicts_per_1000_entering": "66.667", "note": "",
    }  # fmt: skip
    assert [r["clock_start"] for r in rows] == ["07:00:00", "16:00:00", "17:00:00"]
    assert rows[1]["conflicts_per_1000_entering"] == "" and "too short" in rows[1]["note"]
    quarters = member.get(f"/sites/{site.pk}/time-of-day.csv").content.decode().removeprefix(BOM).splitlines()
    assert len(quarters) == 1 + 8 and quarters[1].startswith("07:00:00,900.000,2,1800.000,2,1,3,60,20,,")


def test_a_site_without_counts_has_an_empty_time_of_day(member, site, study) -> None:
    text = member.get(f"/sites/{site.pk}/time-of-day.csv").content.decode().removeprefix(BOM)
    assert text.splitlines() == [",".join(TIME_OF_DAY_CSV_COLUMNS)]


def test_only_the_sites_team_sees_its_time_of_day(site, owner, outsider) -> None:
    _three_studies(site, owner)
    intruder = Client()
    intruder.force_login(outsider)
    assert intruder.get(f"/sites/{site.pk}/time-of-day.csv").status_code == 404
    assert Client().get(f"/sites/{site.pk}/time-of-day.csv").status_code == 302
