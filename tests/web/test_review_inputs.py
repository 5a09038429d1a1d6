"""What a review may say: only the known conflict types, and notes of sane length without control characters."""

from __future__ import annotations

import pytest
from django.test import Client

from conflicts.models import Conflict, ReviewDecision
from core.measures import CONFLICT_TYPES
from tests.results_factory import CID, build_results

pytestmark = pytest.mark.django_db


@pytest.fixture
def conflict(study) -> Conflict:
    build_results(study)
    return Conflict.objects.get(study=study, conflict_id=CID[1])


def _review(client: Client, conflict: Conflict, **data: str) -> str:
    return client.post(f"/conflicts/{conflict.pk}/review/", data, follow=True).content.decode()


def test_the_type_list_offers_the_known_types_only(client_of, conflict) -> None:
    Conflict.objects.filter(pk=conflict.pk).update(conflict_type="x" * 32)  # a type stored before this check
    types = client_of.get(f"/conflicts/{conflict.pk}/").context["types"]
    assert set(types) == {*CONFLICT_TYPES, "unclassified"} == set(Conflict.KNOWN_TYPES)


@pytest.mark.parametrize("new_type", ["x" * 200, "pedestrian-left-turn", "Crossing", "<b>crossing</b>"])
def test_changing_to_an_unknown_type_is_refused_and_nothing_is_stored(client_of, conflict, new_type: str) -> None:
    html = _review(client_of, conflict, decision="retype", new_type=new_type)
    assert "is not a conflict type; choose one of rear_end, crossing" in html
    assert not ReviewDecision.objects.exists()
    conflict.refresh_from_db()
    assert conflict.conflict_type == "pedestrian"


def test_a_known_type_is_taken_and_a_type_sent_with_another_decision_is_ignored(client_of, conflict) -> None:
    _review(client_of, conflict, decision="retype", new_type="crossing")
    _review(client_of, conflict, decision="confirm", new_type="y" * 200)
    conflict.refresh_from_db()
    assert (conflict.conflict_type, conflict.review_status) == ("crossing", "confirmed")
    assert list(ReviewDecision.objects.order_by("id").values_list("new_type", flat=True)) == ["crossing", ""]


def test_a_note_over_2000_characters_is_refused(client_of, conflict) -> None:
    html = _review(client_of, conflict, decision="note", note="n" * 2001)
    assert "The note is 2001 characters long; keep it to 2000." in html
    assert not ReviewDecision.objects.exists()
    _review(client_of, conflict, decision="note", note="n" * 2000)
    assert ReviewDecision.objects.get().note == "n" * 2000


@pytest.mark.parametrize(
    ("note", "code"), [("a\x00b", "U+0000"), ("red \x1b[31m", "U+001B"), ("abc\u202egpj.exe", "U+202E")]
)
def test_a_note_with_control_characters_is_refused(client_of, conflict, note: str, code: str) -> None:
    html = _review(client_of, conflict, decision="confirm", note=note)
    assert f"The note holds control characters ({code})" in html
    assert not ReviewDecision.objects.exists()
    conflict.refresh_from_db()
    assert conflict.review_status == "unreviewed"


def test_a_notes_lines_and_tabs_are_kept_with_a_browsers_line_ends_made_plain(client_of, conflict) -> None:
    _review(client_of, conflict, decision="note", note="  first line\r\n\tsecond\rthird  ")
    assert ReviewDecision.objects.get().note == "first line\n\tsecond\nthird"
