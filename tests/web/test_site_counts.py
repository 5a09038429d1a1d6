"""The site's counts and rates page over all its analysed studies (issue 18, item 5) through Django's test
client: hand-computed totals, rates and the short-observation rule, each study's intervals kept apart in the
pair exposure, the review scope, the CSV, the page reading only the stored summaries (the files deleted, and a
number of queries that does not grow with the studies), the lazy backfill, and team-only access."""

from __future__ import annotations

import csv
import datetime as dt
import io
import re

import pytest
from django.db import connection
from django.test import Client
from django.test.utils import CaptureQueriesContext

from config.storage import delete_stored
from conflicts import results_files
from conflicts.models import Conflict, StudyCountSummary, StudyResults
from conflicts.site_count_tables import SITE_CSV_COLUMNS
from core.spreadsheet import BOM
from tests.page_html import table_rows
from tests.site_counts_factory import HALF_B, HOUR_A, PED, add_conflict, counted_study, crosswalk_site, two_studies

pytestmark = pytest.mark.django_db


def _page(member: Client, site, query: str = "") -> str:
    response = member.get(f"/sites/{site.pk}/counts/{query}")
    assert response.status_code == 200
    return response.content.decode()


def test_the_site_page_adds_up_its_studies_with_hand_computed_rates(member, site, owner) -> None:
    two_studies(site, owner)
    html = _page(member, site)
    studies = table_rows(html, "site-study-table")
    # A: 3 conflicts (all but rejected, the conflict list only) over 40 entering vehicles in 1 h = 75 per 1,000;
    # 2 on the crosswalk over 10 crossings = 200. B: half an hour, too short for a rate.
    assert studies[0] == ["A Tuesday", "10 Mar 2026 07:00", "1 h", "40", "10", "3", "1", "75.00", "2", "200.00"]
    assert studies[1] == ["B Wednesday", "11 Mar 2026 07:00", "30 min", "20", "10", "1", "1", "not given*", "1",
                          "not given*"]  # fmt: skip
    # The site: 4 over 60 in 1 h 30 min = 66.67; 3 over 20 crossings = 150.
    assert studies[2] == ["All studies with counts", "", "1 h 30 min", "60", "20", "4", "2", "66.67", "3", "150.00"]
    rates = {r[0]: r[1:] for r in table_rows(html, "rates-table")}
    assert rates["all conflicts"] == ["4", "60", "entering vehicles", "66.67"]
    assert rates["pedestrian conflicts on Crosswalk N"] == ["3", "20", "crossings of Crosswalk N", "150.00"]
    assert 'id="rates-too-short"' not in html
    # EB through × Crosswalk N: 40 × 10 in A's first quarter + 20 × 10 in B's = 600 (not 60 × 20 = 1,200: the
    # studies' quarters are not one quarter), so 3 / 600 × 1,000 = 5.
    ped = next(r for r in table_rows(html, "pair-table") if r[2] == "Crosswalk N")
    assert ped == ["vehicle–pedestrian", "EB through", "Crosswalk N", "2", "1", "3", "60", "20", "600", "5.00"]
    assert table_rows(html, "site-vehicle-table") == [
        ["EB", "through", "59", "1", "60"], ["EB", "all", "59", "1", "60"], ["All approaches", "all", "59", "1", "60"],
    ]  # fmt: skip
    crossings = table_rows(html, "site-crossing-table")
    assert crossings == [["Crosswalk N", "10", "10", "20"], ["All crosswalks", "10", "10", "20"]]
    assert table_rows(html, "type-table")[-1] == ["all types", "2", "2", "4"]
    site_page = member.get(f"/sites/{site.pk}/").content.decode()
    assert f'href="/sites/{site.pk}/counts/" id="site-counts-link"' in site_page


def test_less_than_an_hour_over_all_studies_gives_no_rate_at_all(member, site, owner) -> None:
    crosswalk_site(site)
    b = counted_study(site, owner, "B", dt.date(2026, 3, 11), HALF_B, (0.0, 1800.0))
    add_conflict(b, 5, 70.0, "pedestrian", PED, ("walk SB", "EB through"), zone="Crosswalk N")
    html = _page(member, site)
    assert re.search(r'id="rates-too-short"><strong>No rates.</strong> 30 min observed: less than 1 hour', html)
    assert {r[0]: r[4] for r in table_rows(html, "rates-table")}["all conflicts"] == "not given*"
    # A second half hour makes an hour: the site's rate is given, each study's still not.
    counted_study(site, owner, "B again", dt.date(2026, 3, 12), HALF_B, (0.0, 1800.0))
    html = _page(member, site)
    studies = table_rows(html, "site-study-table")
    assert [r[7] for r in studies] == ["not given*", "not given*", "25.00"]  # 1 / 40 × 1,000


def test_the_review_scope_and_a_new_review_show_at_once(member, site, owner) -> None:
    a, _ = two_studies(site, owner)
    assert table_rows(_page(member, site, "?scope=confirmed"), "site-study-table")[-1][5] == "0"
    assert table_rows(_page(member, site, "?scope=all"), "site-study-table")[-1][5] == "4"
    Conflict.objects.filter(study=a, conflict_id__startswith="3-").update(review_status="rejected")
    html = _page(member, site)
    assert table_rows(html, "site-study-table")[0][5] == "2"  # all but rejected: the rejection counts at once
    assert table_rows(_page(member, site, "?scope=all"), "site-study-table")[0][5] == "3"
    assert "Review: 1 of 4 conflicts reviewed" in html  # both studies' conflict lists (not the needs-a-look)


def test_the_csv_has_one_row_per_study_and_the_site_total(member, site, owner) -> None:
    a, _ = two_studies(site, owner)
    a.name = "=HYPERLINK(1)"
    a.save()
    response = member.get(f"/sites/{site.pk}/counts.csv?scope=not_rejected")
    assert response.status_code == 200 and response["Content-Type"].startswith("text/csv")
    assert 'filename="main-1st-counts.csv"' in response["Content-Disposition"]
    text = response.content.decode("utf-8")
    assert text.startswith(BOM)
    rows = list(csv.DictReader(io.StringIO(text.removeprefix(BOM))))
    assert list(rows[0]) == list(SITE_CSV_COLUMNS)
    assert [r["study"] for r in rows] == ["'=HYPERLINK(1)", "B Wednesday", "all studies"]
    assert rows[0] | {"study": ""} == {
        "study": "", "recorded_on": "2026-03-10", "start_time": "07:00:00", "observed_s": "3600.000",
        "entering_vehicles": "40", "crossing_pedestrians": "10", "conflicts": "3", "serious": "1",
        "pedestrian_conflicts_on_crosswalks": "2", "conflicts_per_1000_entering": "75.000",
        "pedestrian_conflicts_per_1000_crossings": "200.000", "note": "",
    }  # fmt: skip
    assert rows[1]["conflicts_per_1000_entering"] == "" and "too short" in rows[1]["note"]
    assert rows[2]["conflicts_per_1000_entering"] == "66.667" and rows[2]["entering_vehicles"] == "60"


def test_the_page_reads_only_the_stored_summaries(member, site, owner) -> None:
    """Every results file deleted and the parsed files forgotten: the page still shows the same numbers."""
    two_studies(site, owner)
    before = _page(member, site)
    for results in StudyResults.objects.filter(study__site=site):
        for field in ("counts_csv", "trajectories"):
            delete_stored(getattr(results, field).name)
    results_files._MEMO.clear()
    results_files._STORES.clear()
    after = _page(member, site)
    assert table_rows(after, "site-study-table") == table_rows(before, "site-study-table")
    assert table_rows(after, "pair-table") == table_rows(before, "pair-table")
    assert member.get(f"/sites/{site.pk}/counts.csv").status_code == 200


def test_the_number_of_queries_does_not_grow_with_the_studies(member, site, owner) -> None:
    two_studies(site, owner)
    _page(member, site)
    with CaptureQueriesContext(connection) as two:
        _page(member, site)
    for k in range(4):
        extra = counted_study(site, owner, f"more {k}", dt.date(2026, 4, 1 + k), HOUR_A, (0.0, 3600.0))
        add_conflict(extra, 10 + k, 300.0, "pedestrian", PED, ("walk NB", "EB through"), zone="Crosswalk N")
    with CaptureQueriesContext(connection) as six:
        html = _page(member, site)
    assert len(table_rows(html, "site-study-table")) == 7
    # 11: one more since the footage checks' excluded time is read for every study at once (issue 20).
    assert len(six) == len(two) <= 11, [q["sql"] for q in six.captured_queries]


def test_an_analysis_made_before_the_summaries_is_summarised_once_from_its_counts_file(member, site, owner) -> None:
    crosswalk_site(site)
    a = counted_study(site, owner, "A", dt.date(2026, 3, 10), HOUR_A, (0.0, 3600.0), summary=False)
    assert not StudyCountSummary.objects.filter(study=a).exists()
    first = _page(member, site)
    summary = StudyCountSummary.objects.get(study=a)
    assert summary.counts_file == a.results.counts_csv.name and summary.rows.count() == 8  # 4 quarters × 2 series
    delete_stored(a.results.counts_csv.name)
    results_files._MEMO.clear()
    assert table_rows(_page(member, site), "site-study-table") == table_rows(first, "site-study-table")
    assert table_rows(first, "site-study-table")[0][2:5] == ["1 h", "40", "10"]


def test_studies_without_usable_counts_are_listed_and_left_out_of_the_totals(member, site, owner) -> None:
    two_studies(site, owner)
    old = counted_study(site, owner, "Old analysis", dt.date(2026, 3, 1), HOUR_A, (0.0, 3600.0), summary=False)
    StudyResults.objects.filter(study=old).update(counts_csv="")
    add_conflict(old, 20, 10.0, "rear_end", ("car", "car"), ("EB through", "EB through"))
    broken = counted_study(site, owner, "Broken", dt.date(2026, 3, 2), HOUR_A, (0.0, 3600.0), summary=False)
    delete_stored(broken.results.counts_csv.name)
    html = _page(member, site)
    studies = {r[0]: r for r in table_rows(html, "site-study-table")}
    assert "no counts: made before the counts" in studies["Old analysis"][2]
    assert studies["Old analysis"][3] == "1"  # its conflict is listed ...
    assert "no counts: The counts file cannot be read" in studies["Broken"][2]
    assert studies["All studies with counts"][2:6] == ["1 h 30 min", "60", "20", "4"]  # ... and not in the totals


def test_a_site_without_analysed_studies_says_so(member, site, study) -> None:
    html = _page(member, site)
    assert 'id="no-studies"' in html and "1 study of the site not analysed yet" in html
    assert 'id="site-rates"' not in html
    text = member.get(f"/sites/{site.pk}/counts.csv").content.decode().removeprefix(BOM)
    assert text.splitlines()[1].startswith("all studies,,,0.000,0,0,0,0,0,,,")


def test_only_the_sites_team_sees_its_counts(site, owner, outsider) -> None:
    two_studies(site, owner)
    intruder = Client()
    intruder.force_login(outsider)
    assert intruder.get(f"/sites/{site.pk}/counts/").status_code == 404
    assert intruder.get(f"/sites/{site.pk}/counts.csv").status_code == 404
    assert Client().get(f"/sites/{site.pk}/counts/").status_code == 302
