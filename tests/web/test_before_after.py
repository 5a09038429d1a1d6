"""The before / after page of a site and its CSV (issue 18, item 4) through Django's test client: two studies'
table with answers worked out by hand (10 conflicts over 400 entering vehicles against 2 over 400: p =
158/4096, significant), the review scope, several studies a side, the CSV's columns and BOM, the form and
its empty case, a study without counts left out, the site page's link, and the refusals: a study of another
site or another team, an id that is not a number, an outsider (404), a study on both sides (400)."""

from __future__ import annotations

import datetime as dt
import io
import json
import re

import pandas as pd
import pytest
from django.core.files.base import ContentFile
from django.test import Client

from calibration.services import site_create, zone_save
from conflicts.before_after_tables import CSV_COLUMNS
from conflicts.models import Conflict, StudyResults
from core.measures.counts import USER_COLUMNS, count_table, write_counts
from video_ingest.services import study_create

pytestmark = pytest.mark.django_db

#: An hour: 10 EB right cars and 390 EB through (400 entering vehicles), 20 crossings of Crosswalk N.
HOUR = (
    [(60.0, "EB", "right", "car")] * 10
    + [(900.0 + k, "EB", "through", "car") for k in range(390)]
    + [(100.0, "", "crosswalk:Crosswalk N:NB", "person")] * 20
)


def _study(site, owner, name: str, day: dt.date, *, counts: bool = True):
    """A study of ``site`` whose stored results hold the hour's counts (none with ``counts=False``)."""
    study = study_create(site=site, name=name, recorded_on=day, start_time=dt.time(7, 30), created_by=owner)
    results = StudyResults.objects.create(study=study)
    if counts:
        users = pd.DataFrame(
            [(k, c, "pedestrian" if c == "person" else "vehicle", t, a, m, "") for k, (t, a, m, c) in enumerate(HOUR)],
            columns=list(USER_COLUMNS),
        )
        buffer = io.StringIO()
        start = dt.datetime.combine(day, dt.time(7, 30))
        write_counts(count_table(users, (0.0, 3600.0)), buffer, start=start)
        results.counts_csv.save("counts.csv", ContentFile(buffer.getvalue().encode()), save=True)
    return study


def _conflicts(study, kind: str, n: int, **extra) -> None:
    pedestrian = kind == "pedestrian"
    for k in range(n):
        Conflict.objects.create(
            study=study, conflict_id=f"{k}-{k + 100}-{len(kind)}{k}", t_min_ttc=100.0 + k, x=10.0, y=5.0,
            conflict_type=kind, first_id=str(k), second_id=str(k + 100),
            first_class="person" if pedestrian else "car", second_class="car",
            first_movement="walk NB" if pedestrian else "EB through", second_movement="EB right" if pedestrian else
            "EB through", severity="serious", zone="Crosswalk N" if pedestrian else "", listing="conflict",
            review_status=extra.get("review_status", "unreviewed"),
        )  # fmt: skip


@pytest.fixture
def pair(site, owner):
    """Before: 8 rear-end and 2 pedestrian conflicts on Crosswalk N (and a rejected one); after: 2 rear-end."""
    zone_save(site=site, name="Crosswalk N", kind="crosswalk", polygon=[[8, 0], [12, 0], [12, 20], [8, 20]])
    before = _study(site, owner, "March", dt.date(2026, 3, 10))
    after = _study(site, owner, "April", dt.date(2026, 4, 14))
    _conflicts(before, "rear_end", 8)
    _conflicts(before, "pedestrian", 2)
    Conflict.objects.create(
        study=before, conflict_id="9-9-9", t_min_ttc=300.0, x=10.0, y=5.0, conflict_type="pedestrian",
        first_id="9", second_id="99", first_class="person", second_class="car", first_movement="walk NB",
        second_movement="EB right", severity="serious", zone="Crosswalk N", review_status="rejected",
    )  # fmt: skip
    _conflicts(after, "rear_end", 2)
    return before, after


def _rows(html: str) -> dict[str, list[str]]:
    body = re.search(r'<table[^>]*id="before-after-table".*?<tbody>(.*?)</tbody>', html, re.S).group(1)
    rows = [re.findall(r"<td[^>]*>(.*?)</td>", row, re.S) for row in re.findall(r"<tr[^>]*>(.*?)</tr>", body, re.S)]
    cells = [[re.sub(r"\s+", " ", re.sub(r"<[^>]+>", "", c)).strip() for c in row] for row in rows]
    return {row[0]: row[1:] for row in cells}


def _url(site, before, after, extra: str = "") -> str:
    return f"/sites/{site.pk}/before-after/?before={before.pk}&after={after.pk}{extra}"


def test_two_studies_compared_with_hand_computed_answers(member, site, pair) -> None:
    before, after = pair
    response = member.get(_url(site, before, after))
    assert response.status_code == 200
    html = response.content.decode()
    rows = _rows(html)
    # All conflicts: 10 of 400 entering vehicles (25 per 1,000) against 2 of 400 (5): ratio 0.2; given n = 12,
    # X ~ Binomial(12, 1/2): P(X <= 2) = (1 + 12 + 66) / 4096, two-sided p = 158 / 4096 = 0.0386.
    everything = rows["all conflicts"]
    assert everything[:3] == ["entering vehicles", "10", "400"] and everything[3].startswith("25.00 [")
    assert everything[4:6] == ["2", "400"] and everything[6].startswith("5.00 [")
    assert everything[7].startswith("0.20 [") and everything[8:] == ["-80 %", f"{158 / 4096:.4f}", "yes"]
    # Rear-end: 8 against 2, p = 2 · 56 / 1024: not significant.
    rear = rows["rear-end conflicts"]
    assert rear[1] == "8" and rear[4] == "2" and rear[8:] == ["-75 %", f"{112 / 1024:.4f}", "no"]
    # On the crosswalk: 2 of 20 crossings (100 per 1,000) against none: p = 2 · (1/2)².
    ped = rows["pedestrian conflicts on the crosswalks"]
    assert ped[:4] == ["crossing pedestrians", "2", "20", ped[3]] and ped[3].startswith("100.00 [")
    assert ped[8:] == ["-100 %", "0.5000", "no"]
    pair_row = rows["vehicle–pedestrian: EB right × Crosswalk N"]
    assert pair_row[:3] == ["vehicles × crossings", "2", "200"]  # 10 EB right × 20 crossings, first quarter
    assert "rear-end: EB through × EB through" in rows
    assert f'href="/sites/{site.pk}/before-after.csv?before={before.pk}&amp;after={after.pk}"' in html
    figure = json.loads(re.search(r'<script id="fig-before-after-rates" type="application/json">(.*?)</script>',
                                  html, re.S).group(1))  # fmt: skip
    sides = {t["meta"]["side"]: t for t in figure["data"]}
    assert sides["before"]["x"][0] == 25.0 and sides["after"]["x"][0] == 5.0
    assert sides["before"]["error_x"]["arrayminus"][0] > 0 and sides["after"]["error_x"]["array"][0] > 0
    ratios = json.loads(re.search(r'<script id="fig-before-after-ratios" type="application/json">(.*?)</script>',
                                  html, re.S).group(1))  # fmt: skip
    assert ratios["layout"]["xaxis"]["type"] == "log" and ratios["data"][0]["x"][0] == 0.2
    assert "1 h observed" in html


def test_the_scope_counts_the_rejected_conflict_when_asked(member, site, pair) -> None:
    before, after = pair
    rows = _rows(member.get(_url(site, before, after, "&scope=all")).content.decode())
    assert rows["all conflicts"][1] == "11"
    assert _rows(member.get(_url(site, before, after, "&scope=confirmed")).content.decode())["all conflicts"][1] == "0"


def test_several_studies_a_side_are_added_up(member, site, owner, pair) -> None:
    before, after = pair
    second = _study(site, owner, "March, Thursday", dt.date(2026, 3, 12))
    _conflicts(second, "rear_end", 10)
    html = member.get(_url(site, before, after, f"&before={second.pk}")).content.decode()
    everything = _rows(html)["all conflicts"]
    assert everything[1:3] == ["20", "800"]
    # 10 and 10 over 400 each: no more varied than Poisson, so φ = 1 and no dispersion is shown.
    assert "φ" not in everything[-1]


def test_the_csv_is_the_table_with_a_bom_and_the_documented_columns(member, site, pair) -> None:
    before, after = pair
    response = member.get(f"/sites/{site.pk}/before-after.csv?before={before.pk}&after={after.pk}")
    assert response.status_code == 200 and response["Content-Type"].startswith("text/csv")
    assert response.content.startswith(b"\xef\xbb\xbf")
    assert response["Content-Disposition"] == 'attachment; filename="main-1st-before-after.csv"'
    table = pd.read_csv(io.StringIO(response.content.decode("utf-8-sig")), keep_default_na=False)
    assert list(table.columns) == list(CSV_COLUMNS)
    everything = table.set_index("group_words").loc["all conflicts"]
    assert (everything["before_conflicts"], everything["before_exposure"], everything["after_conflicts"]) == (
        10,
        400,
        2,
    )
    assert (everything["before_per_1000"], everything["ratio"], everything["change_pct"]) == (25.0, 0.2, -80.0)
    assert float(everything["p_value"]) == pytest.approx(158 / 4096, rel=1e-3)
    assert str(everything["significant"]) == "True"


def test_the_form_lists_the_sites_studies_and_says_what_to_do(member, site, pair) -> None:
    html = member.get(f"/sites/{site.pk}/before-after/").content.decode()
    assert 'id="before-after-table"' not in html and "Pick at least one analysed study" in html
    assert html.count(">March — 10 Mar 2026 07:30</option>") == 2 and "April — 14 Apr 2026" in html
    assert f'href="/sites/{site.pk}/before-after/"' in member.get(f"/sites/{site.pk}/").content.decode()


def test_a_study_without_counts_is_left_out_and_the_page_says_why(member, site, owner, pair) -> None:
    before, after = pair
    bare = _study(site, owner, "Not analysed", dt.date(2026, 5, 1), counts=False)
    html = member.get(_url(site, before, after, f"&after={bare.pk}")).content.decode()
    assert "Left out (after): Not analysed: no counts" in html
    assert _rows(html)["all conflicts"][4] == "2"  # the other after study only
    only = member.get(f"/sites/{site.pk}/before-after/?before={before.pk}&after={bare.pk}")
    assert only.status_code == 200 and 'id="before-after-table"' not in only.content.decode()
    assert member.get(f"/sites/{site.pk}/before-after.csv?before={before.pk}&after={bare.pk}").status_code == 404


def test_studies_of_another_site_or_team_and_outsiders_are_refused(
    member, site, owner, outsider, south_team, north_team, pair
) -> None:
    before, after = pair
    other_site = site_create(team=north_team, name="Elm & 2nd", camera_names=["cam1"], created_by=owner)
    elsewhere = _study(other_site, owner, "Elsewhere", dt.date(2026, 3, 10))
    theirs_site = site_create(team=south_team, name="South St", camera_names=["cam1"], created_by=outsider)
    theirs = _study(theirs_site, outsider, "Theirs", dt.date(2026, 3, 10))
    for path in ("before-after/", "before-after.csv"):
        base = f"/sites/{site.pk}/{path}"
        assert member.get(f"{base}?before={before.pk}&after={elsewhere.pk}").status_code == 404
        assert member.get(f"{base}?before={theirs.pk}&after={after.pk}").status_code == 404
        assert member.get(f"{base}?before=x&after={after.pk}").status_code == 404
        assert member.get(f"{base}?before=987654&after={after.pk}").status_code == 404
        intruder = Client()
        intruder.force_login(outsider)
        assert intruder.get(f"{base}?before={before.pk}&after={after.pk}").status_code == 404
        assert intruder.get(f"/sites/{theirs_site.pk}/{path}?before={before.pk}&after={theirs.pk}").status_code == 404
    both = member.get(f"/sites/{site.pk}/before-after/?before={before.pk}&after={before.pk}")
    assert both.status_code == 400 and "cannot be on both sides" in both.content.decode()


def test_a_hostile_movement_name_opens_as_text_in_the_csv(member, site, pair) -> None:
    before, after = pair
    Conflict.objects.filter(study=after).update(first_movement="=HYPERLINK(1)", second_movement="=HYPERLINK(1)")
    text = member.get(f"/sites/{site.pk}/before-after.csv?before={before.pk}&after={after.pk}").content.decode()
    table = pd.read_csv(io.StringIO(text.removeprefix("\ufeff")), keep_default_na=False)
    hostile = table[table["movement_a"].str.contains("HYPERLINK")]
    assert hostile["movement_a"].tolist() == ["'=HYPERLINK(1)"] and hostile["after_conflicts"].tolist() == [2]
    assert not any(str(cell).startswith("=") for cell in table.to_numpy().ravel())
