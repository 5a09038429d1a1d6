"""The study's Pedestrians tab, its crossings CSV and the site's hot spots through Django's test client: the
plan's traces, the tables, the download's layout, a site without crosswalks, and team-only access."""

from __future__ import annotations

import csv
import datetime as dt
import io
import re

import pytest
from django.test import Client

from core.behaviour import ALL_COLUMNS
from tests.crossings_factory import crossing_study, harness_zones
from tests.page_html import page_figure
from tests.results_factory import build_results
from video_ingest.services import study_create

pytestmark = pytest.mark.django_db


def test_the_pedestrians_tab_draws_the_crossings_flows_and_tables(member, study) -> None:
    crossing_study(study)
    response = member.get(f"/studies/{study.pk}/crossings/")
    assert response.status_code == 200
    html = response.content.decode()
    assert 'id="tab-crossings" aria-current="page"' in html
    assert "<strong>8</strong> crossings, <strong>63 %</strong> outside the crosswalks" in html
    figure = page_figure(html, "fig-crossings")
    drawn = [t["meta"] for t in figure["data"] if t.get("meta", {}).get("role") == "crossing"]
    kinds = {m["kind"]: m["count"] for m in drawn}
    assert kinds == {"crosswalk": 3, "near": 1, "away": 4}
    flows = [t["meta"] for t in figure["data"] if t.get("meta", {}).get("role") == "flow"]
    assert {(f["origin"], f["destination"], f["count"]) for f in flows} >= {
        ("Sidewalk West-South", "Sidewalk North-West", 5),
        ("Sidewalk West-South", "Sidewalk East-North", 1),
    }
    assert 'id="od-matrix"' in html and 'id="crossings-table"' in html
    assert html.count('class="kind-away"') == 4 + 1  # four rows of the listing, one of the kinds table
    assert f'href="/studies/{study.pk}/tracks/1/"' in html


def test_the_crossings_csv_is_the_crossings_file_with_a_bom(member, study) -> None:
    crossing_study(study)
    response = member.get(f"/studies/{study.pk}/crossings.csv")
    assert response.status_code == 200 and response["Content-Type"].startswith("text/csv")
    assert "crossings.csv" in response["Content-Disposition"]
    text = response.content.decode("utf-8")
    assert text.startswith("\ufeff")
    rows = list(csv.DictReader(io.StringIO(text.lstrip("\ufeff"))))
    assert list(rows[0]) == list(ALL_COLUMNS) and len(rows) == 8
    assert {r["kind"] for r in rows} == {"crosswalk", "near", "away"}


def test_a_site_without_crosswalks_says_how_to_get_crossings(member, study) -> None:
    crossing_study(study, zones=False)
    html = member.get(f"/studies/{study.pk}/crossings/").content.decode()
    assert 'id="crossings-missing"' in html and "this site has none" in html


def test_a_study_not_analysed_shows_no_results(member, study) -> None:
    response = member.get(f"/studies/{study.pk}/crossings/")
    assert response.status_code == 200 and 'id="crossings-plan"' not in response.content.decode()
    assert member.get(f"/studies/{study.pk}/crossings.csv").status_code == 404


def test_the_site_page_shows_the_hot_spots_of_all_its_studies(member, site, study, owner) -> None:
    crossing_study(study)
    other = study_create(site=site, name="Wednesday", recorded_on=dt.date(2026, 3, 11), start_time=dt.time(7, 30),
                         created_by=owner)  # fmt: skip
    crossing_study(other, t0=50.0)
    html = member.get(f"/sites/{site.pk}/crossings/").content.decode()
    assert '<strong id="site-crossings-total">16</strong> crossings (6 on a crosswalk, 2 near one, 8 away)' in html
    figure = page_figure(html, "fig-hot-spots")
    spots = [t["meta"] for t in figure["data"] if t.get("meta", {}).get("role") == "hot-spot"]
    assert spots == [{"role": "hot-spot", "label": 1, "count": 6}]
    assert re.search(r'<table class="grid" id="hot-spot-table">.*?<td>1</td><td class="num">6</td>', html, re.S)


def test_an_analysis_of_other_tracks_still_opens(member, study) -> None:
    build_results(study)  # the results factory's scene: a pedestrian who starts on its crosswalk
    harness_zones(study.site)
    assert member.get(f"/studies/{study.pk}/crossings/").status_code == 200


def test_outsiders_get_404(outsider, study) -> None:
    crossing_study(study)
    client = Client()
    client.force_login(outsider)
    for url in (f"/studies/{study.pk}/crossings/", f"/studies/{study.pk}/crossings.csv",
                f"/sites/{study.site.pk}/crossings/"):  # fmt: skip
        assert client.get(url).status_code == 404
