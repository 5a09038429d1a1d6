"""Honest rates and a report that says what it counts (issue 17, item 3; the rule: docs/measures.md, "Rates").

24 s of video showed "hours observed 0.01" and "per hour 2551.06"; the report counted unreviewed conflicts
by default and never said how far the review had got.
"""

from __future__ import annotations

import io

import pandas as pd
import pytest
from django.conf import settings

from conflicts.models import Conflict, Track
from conflicts.rates import observed_words, per_hour
from tests.results_factory import CID, build_results

pytestmark = pytest.mark.django_db


@pytest.fixture
def short_study(study):
    """The test scene seen for only 24 s (07:30:00–07:30:24): its first conflict, no others."""
    build_results(study)
    Conflict.objects.filter(study=study).exclude(conflict_id=CID[1]).delete()
    Track.objects.filter(study=study).update(t_first=0.0, t_last=24.0)
    return study


@pytest.mark.parametrize(
    ("hours", "words"),
    [(24 / 3600, "24 s"), (725 / 3600, "12 min 5 s"), (0.5, "30 min"), (3 + 1 / 3, "3 h 20 min"), (2.0, "2 h")],
)
def test_the_time_observed_is_said_in_words(hours: float, words: str) -> None:
    assert observed_words(hours) == words


def test_no_rate_below_an_hour_of_observation() -> None:
    assert per_hour(17, 24 / 3600) is None
    assert per_hour(3, 0.99) is None
    assert per_hour(3, 1.5) == 2.0


def test_a_short_study_shows_its_count_and_time_and_says_why_there_is_no_rate(client_of, short_study) -> None:
    html = client_of.get(f"/studies/{short_study.pk}/summary/", {"scope": "all"}).content.decode()
    assert "0.01" not in html and "3600.00" not in html and "150.00" not in html
    assert '<td class="num">24 s</td>' in html
    assert "not given*" in html
    assert "No rate per hour is given for less than 1 hour of observation" in html


def test_the_summary_csv_says_what_the_page_says(client_of, short_study) -> None:
    response = client_of.get(f"/studies/{short_study.pk}/summary.csv", {"scope": "all"})
    summary = pd.read_csv(io.StringIO(response.content.decode()), keep_default_na=False)
    assert list(summary.columns[:4]) == ["day_type", "period", "hours", "total"]
    total = summary.iloc[-1]
    assert (total["observed"], total["per_hour"], total["total"]) == ("24 s", "", 1)
    assert set(summary["per_hour"]) == {""}, "no rate from 24 s in any row"


def test_a_long_enough_period_keeps_its_rate(client_of, study) -> None:
    build_results(study)  # 07:30 to 17:00:10: the morning peak is 1 h 30 min, the evening peak 30 min 10 s
    rows = client_of.get(f"/studies/{study.pk}/summary/", {"scope": "all"}).context["period_rows"]
    cells = {(r["day_type"], r["period"]): r for r in rows}
    morning, evening = cells[("weekday", "morning peak")], cells[("weekday", "evening peak")]
    assert morning["observed"] == "1 h 30 min" and morning["per_hour"] == pytest.approx(1 / 1.5)
    assert evening["observed"] == "30 min 10 s" and evening["per_hour"] is None and evening["withheld"]


def test_the_report_counts_confirmed_conflicts_unless_asked_and_says_how_far_review_has_got(client_of, study) -> None:
    build_results(study)
    url = f"/studies/{study.pk}/report/"
    first = client_of.get(url)
    assert first.context["scope"] == "confirmed"
    assert first.context["rows"] == []
    assert "0 of 3 conflicts reviewed (0 confirmed, 0 rejected, 3 not reviewed)" in first.content.decode()
    conflicts = {c.conflict_id: c.pk for c in Conflict.objects.filter(study=study)}
    client_of.post(f"/conflicts/{conflicts[CID[1]]}/review/", {"decision": "confirm"})
    client_of.post(f"/conflicts/{conflicts[CID[2]]}/review/", {"decision": "reject"})
    confirmed = client_of.get(url)
    html = confirmed.content.decode()
    assert [r.conflict.conflict_id for r in confirmed.context["rows"]] == [CID[1]]
    assert "2 of 3 conflicts reviewed (1 confirmed, 1 rejected, 1 not reviewed)" in html
    assert "This report counts confirmed conflicts only (1 conflict)" in html
    assert "unreviewed-warning" not in html
    wider = client_of.get(url, {"scope": "not_rejected"}).content.decode()
    assert "including those not reviewed yet" in wider
    assert 'class="unreviewed-warning"' in wider


def test_the_printed_report_has_a_running_header_and_page_numbers(client_of, study) -> None:
    build_results(study)
    study.name = 'Tuesday "AM" </style><b>'
    study.save(update_fields=["name"])
    html = client_of.get(f"/studies/{study.pk}/report/", {"scope": "all"}).content.decode()
    assert 'href="/static/css/print.css"' in html
    print_css = (settings.BASE_DIR / "static" / "css" / "print.css").read_text()
    assert 'content: "Page " counter(page) " of " counter(pages)' in print_css
    head = html[html.index("<style>@media print") : html.index("</style>", html.index("<style>@media print"))]
    assert "@top-left" in head and "Tuesday \\22 AM\\22  \\3c \\2f style" in head
    assert "<b>" not in head and "</style><b>" not in html
    assert '<td class="cid">' in html
