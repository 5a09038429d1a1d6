"""Speeds in the reader's unit (issue 17, item 7: "speeds in km/h or mph by a study or user setting").

Each user chooses m/s, km/h or mph (accounts.models.DisplaySettings) with the form under the results tabs;
every page that writes a speed converts it and says the unit. Stored data, files and CSVs stay in m/s.
"""

from __future__ import annotations

import io
import json

import pandas as pd
import pytest
from django.test import Client

from accounts.models import DisplaySettings
from accounts.units import KM_H, MPH, speed_unit
from conflicts.models import Conflict
from tests.results_factory import CID, build_results

pytestmark = pytest.mark.django_db


@pytest.fixture
def results(study):
    build_results(study)
    return study


def _choose(client: Client, unit: str, back_to: str = "/") -> object:
    return client.post("/settings/speed-unit/", {"speed_unit": unit, "next": back_to})


def _conflict(study, number: int = 1) -> Conflict:
    return Conflict.objects.get(study=study, conflict_id=CID[number])


def test_the_units_convert_exactly() -> None:
    assert KM_H.of(10.0) == pytest.approx(36.0)
    assert MPH.of(44.704) == pytest.approx(100.0)  # 100 mph is 44.704 m/s by definition
    assert KM_H.of(None) is None and KM_H.of(float("nan")) is None
    assert speed_unit("furlongs").label == "m/s"


def test_speeds_are_in_m_s_until_a_user_chooses(client_of, study, results) -> None:
    html = client_of.get(f"/studies/{study.pk}/conflicts/").content.decode()
    assert "MaxS (m/s)" in html and "Speeds (m/s)" in html
    assert '<td class="num conflict-max-s">8.0</td>' in html
    assert 'id="speed-unit-form"' in html and 'name="csrfmiddlewaretoken"' in html


def test_choosing_km_h_converts_every_page_and_goes_back(client_of, study, results) -> None:
    table = f"/studies/{study.pk}/conflicts/?sort=ttc"
    response = _choose(client_of, "km_h", table)
    assert response.status_code == 302 and response["Location"] == table

    html = client_of.get(table).content.decode()
    assert "MaxS (km/h)" in html and "ΔS (km/h)" in html and "Speeds (km/h)" in html
    assert '<td class="num conflict-max-s">28.8</td>' in html  # 8.0 m/s
    assert '<td class="num conflict-delta-s">23.8</td>' in html  # 6.6 m/s
    assert "5.0 / 28.8" in html  # the person's 1.4 m/s and the car's 8.0 m/s at the minimum
    assert '<option value="km_h" selected>' in html

    page = client_of.get(f"/conflicts/{_conflict(study).pk}/")
    detail = page.content.decode()
    assert '<dd id="max-s-delta-s">28.8 · 23.8 km/h</dd>' in detail
    assert '<strong id="head-speeds">5.0 / 28.8 km/h</strong>' in detail
    speeds = page.context["figures"]["speeds"]
    assert speeds["layout"]["yaxis"]["title"]["text"] == "speed (km/h)"
    assert speeds["data"][1]["y"][0] == pytest.approx(28.8)

    track = client_of.get(f"/studies/{study.pk}/tracks/2/")
    assert '<dd id="track-mean-speed">28.80 km/h</dd>' in track.content.decode()
    assert track.context["figures"]["profiles"]["layout"]["yaxis"]["title"]["text"] == "speed (km/h)"
    assert track.context["figures"]["path"]["data"][0]["marker"]["colorbar"]["title"]["text"] == "km/h"

    report = client_of.get(f"/studies/{study.pk}/report/", {"scope": "all"}).content.decode()
    assert '<th class="num">Speeds (km/h)</th>' in report and "5.0 / 28.8" in report

    overview = json.loads(client_of.get(f"/studies/{study.pk}/results/overview.json").content)
    paths = {t["name"]: t for t in overview["figure"]["data"] if t["meta"]["role"] == "paths"}
    assert "km/h" in paths["car"]["hovertemplate"] and "m/s" not in paths["car"]["hovertemplate"]


def test_mph_on_the_conflict_page(client_of, study, results) -> None:
    _choose(client_of, "mph")
    detail = client_of.get(f"/conflicts/{_conflict(study).pk}/").content.decode()
    assert '<dd id="max-s-delta-s">17.9 · 14.8 mph</dd>' in detail  # 8.0 and 6.6 m/s


def test_the_choice_is_each_users_own(client_of, study, results, owner, teammate) -> None:
    _choose(client_of, "mph")
    other = Client()
    other.force_login(teammate)
    assert "MaxS (m/s)" in other.get(f"/studies/{study.pk}/conflicts/").content.decode()
    assert "MaxS (mph)" in client_of.get(f"/studies/{study.pk}/conflicts/").content.decode()
    assert list(DisplaySettings.objects.values_list("user", "speed_unit")) == [(owner.pk, "mph")]


def test_the_downloads_and_stored_values_stay_in_m_s(client_of, study, results) -> None:
    _choose(client_of, "km_h")
    csv = client_of.get(f"/studies/{study.pk}/conflicts.csv").content.decode()
    table = pd.read_csv(io.StringIO(csv))
    row = table[table["conflict_id"] == "C" + CID[1]].iloc[0]  # downloads write C<id> (core.spreadsheet.text_id)
    assert (row["max_s"], row["delta_s"], row["first_speed"], row["second_speed"]) == (8.0, 6.6, 1.4, 8.0)
    assert _conflict(study).max_s == 8.0


def test_a_bad_unit_or_a_get_is_refused_and_a_foreign_next_goes_home(client_of, owner) -> None:
    assert _choose(client_of, "furlongs").status_code == 400
    assert not DisplaySettings.objects.exists()
    assert client_of.get("/settings/speed-unit/").status_code == 405
    response = _choose(client_of, "km_h", "https://evil.example/phish")
    assert response.status_code == 302 and response["Location"] == "/"
    assert DisplaySettings.objects.get(user=owner).speed_unit == "km_h"


def test_the_form_needs_its_csrf_token(owner) -> None:
    client = Client(enforce_csrf_checks=True)
    client.force_login(owner)
    assert _choose(client, "km_h").status_code == 403
