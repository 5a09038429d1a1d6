"""Review actions through Django's test client: the conflict an action lands on, undo and reset as new
decisions, the bulk review's confirmed selection, the table's range filters, types in words, the favicon
(issue 17, items 1, 7 and 8). The browser tests (tests/browser/test_review_*.py) drive the same in Chromium."""

from __future__ import annotations

import io

import pandas as pd
import pytest
from django.core.exceptions import ValidationError
from django.test import Client

from conflicts.models import Conflict, ReviewDecision
from conflicts.services import conflict_review, conflicts_store, next_undoable, review_undo
from tests.results_factory import CID, NUMBER, build_results

pytestmark = pytest.mark.django_db


@pytest.fixture
def results(study):
    return build_results(study)


def _pk(study, number: int) -> int:
    return Conflict.objects.get(study=study, conflict_id=CID[number]).pk


def _status(study, number: int) -> str:
    return Conflict.objects.get(study=study, conflict_id=CID[number]).review_status


def _numbers(response) -> list[int]:
    return [NUMBER[r.conflict.conflict_id] for r in response.context["rows"]]


def test_a_change_of_type_or_an_unchecked_next_stays_on_the_conflict(client_of, study, results) -> None:
    one = _pk(study, 1)
    url = f"/conflicts/{one}/review/"
    retyped = client_of.post(url, {"decision": "retype", "new_type": "crossing", "then": "next", "then_sent": "1"})
    assert retyped["Location"] == f"/conflicts/{one}/", "a change of type never moves on"
    stay = client_of.post(url, {"decision": "reject", "then_sent": "1"})
    assert stay["Location"] == f"/conflicts/{one}/"
    html = client_of.get(f"/conflicts/{one}/").content.decode()
    assert 'id="review-then" checked' not in html, "the unchecked box sticks"
    moved = client_of.post(url, {"decision": "confirm", "then": "next", "then_sent": "1", "sort": "x"})
    assert moved["Location"] == f"/conflicts/{_pk(study, 2)}/"
    assert 'id="review-then" checked' in client_of.get(f"/conflicts/{one}/").content.decode()


def test_the_next_unreviewed_follows_the_tables_order_and_keeps_its_query(client_of, study, results) -> None:
    three = _pk(study, 3)
    response = client_of.post(f"/conflicts/{three}/review/?sort=-ttc", {"decision": "reject", "then": "next"})
    assert response["Location"] == f"/conflicts/{_pk(study, 2)}/?sort=-ttc", "after 3 in TTC order comes 2, not 1"
    page = client_of.get(f"/conflicts/{_pk(study, 2)}/?sort=-ttc")
    assert page.context["neighbours"]["previous"] == three
    assert f'href="/studies/{study.pk}/conflicts/?sort=-ttc"' in page.content.decode(), "the Conflicts tab keeps it"


def test_undo_puts_back_what_was_before_as_a_new_decision_and_survives_a_re_analysis(study, owner, results) -> None:
    conflict = Conflict.objects.get(pk=_pk(study, 1))
    confirm = conflict_review(conflict=conflict, user=owner, decision="confirm")
    retype = conflict_review(conflict=conflict, user=owner, decision="retype", new_type="crossing")
    with pytest.raises(ValidationError, match="cannot be undone"):
        review_undo(decision=confirm, user=owner)  # the conflict changed since: undo the type first
    undo = review_undo(decision=retype, user=owner)
    assert next_undoable(conflict) == confirm, "undo walks back one change at a time"
    review_undo(decision=ReviewDecision.objects.get(pk=confirm.pk), user=owner)
    for done in (retype, confirm, undo):
        with pytest.raises(ValidationError, match="cannot be undone"):
            review_undo(decision=done, user=owner)  # undone already, or an undo itself
    conflict.refresh_from_db()
    assert (conflict.review_status, conflict.conflict_type) == ("unreviewed", "pedestrian")
    kinds = list(ReviewDecision.objects.filter(conflict=conflict).values_list("decision", "new_type", "undoes"))
    assert kinds == [("confirm", "", None), ("retype", "crossing", None), ("retype", "pedestrian", retype.pk),
                     ("reset", "", confirm.pk)]  # fmt: skip
    rows = list(Conflict.objects.filter(study=study).values())
    for row in rows:
        row["conflict_type"] = "pedestrian" if row["conflict_id"] == CID[1] else row["conflict_type"]
    conflicts_store(study=study, conflicts=rows)  # the same events again: the decisions are replayed
    conflict.refresh_from_db()
    assert conflict.review_status == "unreviewed"
    # "unreviewed" is also what a dropped history would leave: the four decisions must still be this conflict's.
    assert ReviewDecision.objects.filter(conflict=conflict).count() == 4
    assert next_undoable(conflict) is None, "everything undone before the re-analysis stays undone"


def test_an_undo_through_the_page_is_refused_for_outsiders_and_once_overtaken(
    client_of, study, owner, outsider, south_team, results
) -> None:
    one = _pk(study, 1)
    client_of.post(f"/conflicts/{one}/review/", {"decision": "reject", "then": "next", "then_sent": "1"})
    decision = ReviewDecision.objects.get()
    page = client_of.get(f"/conflicts/{_pk(study, 2)}/")
    assert page.context["undo"] == decision, "the next conflict offers to undo the reject of the one before"
    stranger = Client()
    stranger.force_login(outsider)
    assert stranger.post(f"/reviews/{decision.pk}/undo/").status_code == 404
    assert _status(study, 1) == "rejected"
    response = client_of.post(f"/reviews/{decision.pk}/undo/?sort=-ttc")
    assert response["Location"] == f"/conflicts/{one}/?sort=-ttc"
    assert _status(study, 1) == "unreviewed"
    again = client_of.post(f"/reviews/{decision.pk}/undo/", follow=True)
    assert "cannot be undone" in again.content.decode()
    assert ReviewDecision.objects.count() == 2


def test_bulk_review_confirms_the_count_and_refuses_a_changed_selection(client_of, study, owner, results) -> None:
    url = f"/studies/{study.pk}/conflicts/review/?ttc_max=1.35"
    confirm = client_of.get(url + "&decision=reject")
    assert confirm.status_code == 200
    assert confirm.context["count"] == 2
    count, digest = confirm.context["count"], confirm.context["digest"]
    # Someone else's analysis or filter change between the confirmation and the POST: a third row matches.
    Conflict.objects.filter(study=study, conflict_id=CID[3]).update(ttc=1.0)
    refused = client_of.post(url, {"decision": "reject", "count": count, "digest": digest})
    assert refused.status_code == 409
    assert "it now holds 3" in refused.content.decode()
    assert not ReviewDecision.objects.exists(), "nothing recorded"
    fresh = refused.context
    done = client_of.post(url, {"decision": "reject", "count": fresh["count"], "digest": fresh["digest"]})
    assert done["Location"] == f"/studies/{study.pk}/conflicts/?ttc_max=1.35"
    assert [_status(study, n) for n in (1, 2, 3)] == ["rejected"] * 3
    assert ReviewDecision.objects.filter(decision="reject").count() == 3, "one decision per conflict"
    reset = client_of.get(url + "&decision=reset").context
    client_of.post(url, {"decision": "reset", "count": reset["count"], "digest": reset["digest"]})
    assert [_status(study, n) for n in (1, 2, 3)] == ["unreviewed"] * 3
    assert client_of.get(url + "&decision=delete").status_code == 400


def test_an_outsider_cannot_see_or_send_a_bulk_review(client_of, study, outsider, south_team, results) -> None:
    assert client_of.get(f"/studies/{study.pk}/conflicts/review/?decision=confirm").status_code == 200
    client = Client()
    client.force_login(outsider)
    url = f"/studies/{study.pk}/conflicts/review/"
    assert client.get(url, {"decision": "confirm"}).status_code == 404
    assert client.post(url, {"decision": "confirm", "count": "3", "digest": "x"}).status_code == 404
    assert not ReviewDecision.objects.exists()


@pytest.mark.parametrize(
    ("query", "expected"),
    [
        ({"ttc_min": "1.0"}, [2, 3]),
        ({"ttc_min": "0.5", "ttc_max": "1.3"}, [1, 2]),
        ({"pet_max": "2.0"}, [1]),  # conflict 2 has no PET: a bound leaves it out
        ({"max_s_min": "9"}, []),
        ({"delta_s_max": "6"}, []),  # every ΔS of the scene is 6.6 m/s, every angle 90°
        ({"angle_max": "80"}, []),
        ({"angle_min": "100"}, []),
        ({"delta_s_min": "6", "angle_min": "80", "angle_max": "100", "ttc_max": "1.0"}, [1]),
    ],
)
def test_the_range_filters_narrow_the_table_and_its_export(client_of, study, results, query, expected) -> None:
    response = client_of.get(f"/studies/{study.pk}/conflicts/", query)
    assert _numbers(response) == expected
    csv = client_of.get(f"/studies/{study.pk}/conflicts.csv", query)
    frame = pd.read_csv(io.StringIO(csv.content.decode()), dtype=str)
    assert sorted(NUMBER[c.removeprefix("C")] for c in frame["conflict_id"]) == expected  # C<id>: text_id


def test_a_range_out_of_bounds_is_an_error_not_a_filter(client_of, study, results) -> None:
    response = client_of.get(f"/studies/{study.pk}/conflicts/", {"angle_max": "500", "ttc_min": "abc"})
    assert _numbers(response) == [1, 2, 3]
    assert set(response.context["form"].errors) == {"angle_max", "ttc_min"}


def test_types_are_shown_in_words_and_exported_as_codes(client_of, study, results) -> None:
    html = client_of.get(f"/studies/{study.pk}/conflicts/").content.decode()
    assert '<option value="pedestrian">vehicle–pedestrian</option>' in html
    detail = client_of.get(f"/conflicts/{_pk(study, 1)}/").content.decode()
    assert '<option value="head_on">head-on</option>' in detail
    assert "vehicle–pedestrian at t = 7.0 s" in client_of.get(f"/studies/{study.pk}/tracks/1/").content.decode()
    csv = client_of.get(f"/studies/{study.pk}/conflicts.csv").content.decode()
    assert ",pedestrian," in csv and "vehicle–pedestrian" not in csv


def test_every_page_names_a_real_favicon(client_of, study, results) -> None:
    html = Client().get("/login/").content.decode()
    assert '<link rel="icon" href="/static/favicon.ico"' in html
    icon = Client().get("/static/favicon.ico")
    assert icon.status_code == 200
    body = b"".join(icon.streaming_content) if icon.streaming else icon.content
    assert body[:4] == b"\x00\x00\x01\x00", "an ICO file"


def test_a_bulk_review_of_another_list_stays_on_that_list(client_of, study) -> None:
    build_results(study, other_lists=True)
    table = client_of.get(f"/studies/{study.pk}/conflicts/", {"listing": "overlap"}).content.decode()
    assert f'href="/studies/{study.pk}/conflicts/review/?listing=overlap&amp;decision=confirm"' in table
    url = f"/studies/{study.pk}/conflicts/review/?listing=overlap"
    confirm = client_of.get(url + "&decision=confirm").context
    assert confirm["count"] == 1
    client_of.post(url, {"decision": "confirm", "count": confirm["count"], "digest": confirm["digest"]})
    confirmed = Conflict.objects.filter(study=study, review_status="confirmed")
    assert list(confirmed.values_list("listing", flat=True)) == ["overlap"]
    overlap = confirmed.get()
    page = client_of.get(f"/conflicts/{overlap.pk}/").content.decode()
    assert f'href="/studies/{study.pk}/conflicts/?listing=overlap" id="tab-conflicts"' in page
