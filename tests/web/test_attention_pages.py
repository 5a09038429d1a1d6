"""The pedestrian conflict page's attention section: the orientation track, the sentence and the level."""

from __future__ import annotations

import pytest
from django.test import Client

from conflicts.models import Conflict
from tests.attention_factory import ENTRY_S, LOOK_TO_S, build_attention_results
from tests.results_factory import CID

pytestmark = pytest.mark.django_db


def _page(owner, study, number: int):
    client = Client()
    client.force_login(owner)
    conflict = Conflict.objects.get(study=study, conflict_id=CID[number])
    return client.get(f"/conflicts/{conflict.pk}/")


def test_a_pedestrian_who_looked_before_stepping_out(owner, study) -> None:
    build_attention_results(study)
    response = _page(owner, study, 1)
    attention = response.context["figures"]["attention"]
    seconds = round(ENTRY_S - LOOK_TO_S, 1)
    assert attention.sentence == f"looked toward the vehicle {seconds:.1f} s before stepping out"
    assert attention.level == "Risk"
    names = [trace["name"] for trace in attention.figure["data"]]
    assert names[:3] == ["bearing to the vehicle", "body heading", "head heading"]
    html = response.content.decode()
    assert f"looked toward the vehicle {seconds:.1f} s before stepping out" in html
    assert 'id="attention-plot" data-figure="fig-attention"' in html


def test_did_not_look_and_orientation_unknown(owner, study, teammate) -> None:
    build_attention_results(study, looks=False)
    assert "did not look toward the vehicle" in _page(owner, study, 1).content.decode()
    build_attention_results(study, orientation=False)
    html = _page(owner, study, 1).content.decode()
    assert "orientation unknown before stepping out" in html and "fig-attention" not in html


def test_no_attention_section_for_a_pair_without_a_pedestrian(owner, study) -> None:
    build_attention_results(study)
    response = _page(owner, study, 2)  # car 3 and bicycle 4
    assert response.context["figures"]["attention"] is None
    assert 'id="attention"' not in response.content.decode()
