"""Types in words and one date format on the results pages (issue 17, item 7's loose ends).

The summary and report tables showed ``pedestrian`` and ``head_on`` where the conflict table said
"vehicle–pedestrian"; dates were written five ways ("Tuesday 10 March 2026", "Tue 10 Mar 2026",
"2026-03-10 07:30", "Wed 11 Mar 07:30:05", "10 Mar 2026").
"""

from __future__ import annotations

import datetime as dt
import re

import pytest

from conflicts.clock import clock_text
from conflicts.models import Conflict
from tests.results_factory import build_results

pytestmark = pytest.mark.django_db


def test_the_summary_and_report_tables_say_the_types_in_words(client_of, study) -> None:
    build_results(study)
    summary = client_of.get(f"/studies/{study.pk}/summary/", {"scope": "all"}).content.decode()
    report = client_of.get(f"/studies/{study.pk}/report/", {"scope": "all"}).content.decode()
    for html in (summary, report):
        by_type = html.split('id="by-type"')[1].split("</table>")[0]
        assert "<td>vehicle–pedestrian</td>" in by_type and "<td>pedestrian</td>" not in by_type
    listed = report.split('id="report-conflicts"')[1].split("</table>")[0]
    assert "<td>vehicle–pedestrian</td>" in listed and "<td>pedestrian</td>" not in listed
    # The box plot's groups too (its names are the figure's JSON, not a table's cells).
    assert '"name": "vehicle\\u2013pedestrian"' in summary


def test_a_later_days_clock_time_uses_the_one_date_format() -> None:
    first = dt.date(2026, 3, 10)
    assert clock_text(dt.datetime(2026, 3, 10, 7, 30, 5), first) == "07:30:05"
    assert clock_text(dt.datetime(2026, 3, 11, 7, 30, 5), first) == "11 Mar 2026 07:30:05"


def test_the_study_pages_write_dates_one_way(client_of, study) -> None:
    build_results(study)
    conflict = Conflict.objects.filter(study=study).order_by("t_min_ttc").first()
    client_of.post(f"/conflicts/{conflict.pk}/review/", {"decision": "confirm"})
    pages = {
        "study": f"/studies/{study.pk}/",
        "site": f"/sites/{study.site_id}/",
        "results": f"/studies/{study.pk}/results/",
        "conflict": f"/conflicts/{conflict.pk}/",
    }
    for name, url in pages.items():
        html = client_of.get(url).content.decode()
        assert not re.search(r"\b(Mon|Tue|Wed|Thu|Fri|Sat|Sun)[a-z]* \d|\bMarch\b", html), name  # no weekday
        assert not re.search(r"\b2026-03-\d\d\b", html), name
    assert "Recorded 10 Mar 2026 from 07:30" in client_of.get(pages["study"]).content.decode()
    history = client_of.get(pages["conflict"]).content.decode()
    assert re.search(r"<td>\d{1,2} [A-Z][a-z]{2} \d{4} \d\d:\d\d</td>", history)
