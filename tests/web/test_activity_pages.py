"""The pedestrians' pages: a study's activity map and crosswalk attention, the site's map; team only."""

from __future__ import annotations

import pytest
from django.test import Client

from tests.attention_factory import build_attention_results
from tests.results_factory import analysed_study, trajectories_frame

pytestmark = pytest.mark.django_db

WAITING = [("1", "person", 0.0, 20.0, 5.0, 5.0, 0.0, 0.0)]


def _client(user) -> Client:
    client = Client()
    client.force_login(user)
    return client


def test_the_studys_pedestrian_page_has_the_map_and_the_crosswalks_attention(owner, study) -> None:
    build_attention_results(study)
    response = _client(owner).get(f"/studies/{study.pk}/pedestrians/")
    assert response.status_code == 200
    rows = {row.zone: row for row in response.context["attention_rows"]}
    assert rows["Crosswalk N"].looked == 1 and rows["Crosswalk N"].sentence == "looked before stepping out: 100%"
    html = response.content.decode()
    assert "looked before stepping out: 100%" in html
    figure = response.context["figure"]
    assert [t["type"] for t in figure["data"]] == ["heatmap", "scatter"]
    assert 'data-figure="fig-activity"' in html and 'id="tab-pedestrians"' in html
    dwell = _client(owner).get(f"/studies/{study.pk}/pedestrians/?layer=dwell")
    assert dwell.context["layer"] == "dwell"


def test_the_sites_activity_page_adds_its_studies(owner, study, site) -> None:
    build_attention_results(study)
    analysed_study(site, owner, "Wednesday", trajectories_frame(WAITING, cameras=False))
    response = _client(owner).get(f"/sites/{site.pk}/activity/")
    assert response.status_code == 200
    assert response.context["summary"].studies == 2
    assert "All 2 analysed studies of this site added up" in response.content.decode()


def test_outsiders_get_404(outsider, study, site) -> None:
    build_attention_results(study)
    client = _client(outsider)
    assert client.get(f"/studies/{study.pk}/pedestrians/").status_code == 404
    assert client.get(f"/sites/{site.pk}/activity/").status_code == 404
