"""A conflict keeps its identity across re-analyses; decisions that match nothing any more are shown, not hidden.

Each run's flags are matched one-to-one to the stored ones (same class pair, minimum TTC within 1 s and 3 m):
a match keeps the row, its primary key (URL) and its reviews; an old flag without one is gone (its URL says
so) and its decisions are listed on the study page until a later run finds the event again or they are
dismissed.
"""

from __future__ import annotations

import pytest
from django.test import Client

from conflicts.models import Conflict, ConflictAlias, ReviewDecision
from conflicts.services import conflict_review, results_store

pytestmark = pytest.mark.django_db

TRACKS = [
    {"track_id": k, "class": c, "t_first": 0.0, "t_last": 99.0, "length_m": 50.0, "mean_speed": 5.0}
    for k, c in ((1, "person"), (2, "car"), (3, "person"), (4, "car"))
]


def _row(conflict_id: str, t: float, x: float, ids=("1", "2"), kind: str = "pedestrian") -> dict[str, object]:
    return {
        "conflict_id": conflict_id,
        "t_min_ttc": t,
        "x": x,
        "y": 4.0,
        "conflict_type": kind,
        "first_id": ids[0],
        "second_id": ids[1],
        "first_class": "person",
        "second_class": "car",
        "ttc": 1.2,
        "severity": "conflict",
        "zone": "",
        "cameras": "cam1",
    }


def _store(study, *rows: dict[str, object]) -> None:
    results_store(study=study, tracks=TRACKS, conflicts=list(rows))


def _get(study, conflict_id: str) -> Conflict:
    return Conflict.objects.get(study=study, conflict_id=conflict_id)


def test_a_re_run_keeps_each_events_row_even_when_the_ids_trade_places(study, owner) -> None:
    _store(study, _row("1-2-100", 10.0, 2.0), _row("3-4-500", 50.0, 9.0, ids=("3", "4")))
    a, b = _get(study, "1-2-100"), _get(study, "3-4-500")
    conflict_review(conflict=a, user=owner, decision="reject", note="a shadow")
    conflict_review(conflict=b, user=owner, decision="retype", new_type="crossing")
    # Tracking ran again: the track ids (and so the text ids) trade places; times and places move a little.
    _store(study, _row("3-4-103", 10.3, 2.5, ids=("3", "4")), _row("1-2-501", 50.2, 8.0))
    assert Conflict.objects.get(pk=a.pk).conflict_id == "3-4-103"
    assert Conflict.objects.get(pk=b.pk).conflict_id == "1-2-501"
    assert Conflict.objects.get(pk=a.pk).review_status == "rejected"
    assert Conflict.objects.get(pk=b.pk).conflict_type == "crossing"
    assert not ConflictAlias.objects.exists()
    assert not ReviewDecision.objects.unmatched().exists()


def test_decisions_go_one_to_one_to_the_events_of_the_new_run(study, owner) -> None:
    _store(study, _row("a", 10.0, 2.0), _row("b", 10.8, 2.0, ids=("3", "4")))
    conflict_review(conflict=_get(study, "a"), user=owner, decision="confirm")
    conflict_review(conflict=_get(study, "b"), user=owner, decision="reject")
    # Both old conflicts are nearest to the one at 10.4 s; the one at 9.2 s is in reach of the first only.
    _store(study, _row("n1", 10.4, 2.0, ids=("7", "8")), _row("n2", 9.2, 2.0, ids=("5", "6")))
    assert (_get(study, "n1").review_status, _get(study, "n2").review_status) == ("rejected", "confirmed")
    assert not ReviewDecision.objects.unmatched().exists()


def test_decisions_of_gone_conflicts_are_listed_on_the_study_page_and_may_be_dismissed(study, owner, client_of):
    # Eleven conflicts, each reviewed; a clip is deleted and the re-run keeps two of the events.
    _store(study, *(_row(f"c{k}", 10.0 + 20 * k, 2.0) for k in range(11)))
    for k in range(11):
        conflict_review(conflict=_get(study, f"c{k}"), user=owner, decision="note", note=f"seen {k}")
    kept = [_get(study, "c0").pk, _get(study, "c1").pk]
    _store(study, _row("c0", 10.2, 2.0), _row("c1", 30.1, 2.0))
    assert sorted(Conflict.objects.filter(study=study).values_list("pk", flat=True)) == kept
    assert ReviewDecision.objects.count() == 11, "a decision is never deleted"
    unmatched = list(ReviewDecision.objects.filter(study=study).unmatched())
    assert [d.note for d in unmatched] == [f"seen {k}" for k in range(2, 11)]
    html = client_of.get(f"/studies/{study.pk}/").content.decode()
    assert "Reviews that no longer match a conflict" in html
    assert html.count('class="unmatched-review"') == 9
    assert "07:30:50" in html  # conflict c2, 50 s after the study's start, with its road users and type
    assert "person 1 – car 2" in html
    assert "vehicle–pedestrian" in html
    assert "seen 2" in html
    response = client_of.post(f"/reviews/{unmatched[0].pk}/dismiss/")
    assert response.status_code == 302
    assert response["Location"] == f"/studies/{study.pk}/"
    html = client_of.get(f"/studies/{study.pk}/").content.decode()
    assert html.count('class="unmatched-review"') == 8
    dismissed = ReviewDecision.objects.get(pk=unmatched[0].pk)
    assert (dismissed.dismissed_by, dismissed.conflict) == (owner, None), "kept, with who dismissed it"


def test_a_gone_conflicts_url_says_so_and_a_review_sent_to_it_is_not_recorded(study, owner, client_of) -> None:
    _store(study, _row("a", 10.0, 2.0))
    pk = _get(study, "a").pk
    _store(study)
    page = client_of.get(f"/conflicts/{pk}/", follow=True)
    assert page.redirect_chain == [(f"/studies/{study.pk}/", 302)]
    assert "is gone: the latest analysis found no event like it" in page.content.decode()
    page = client_of.post(f"/conflicts/{pk}/review/", {"decision": "confirm"}, follow=True)
    assert "Your decision was not recorded" in page.content.decode()
    assert not ReviewDecision.objects.exists()


def test_a_conflict_that_comes_back_takes_its_decisions_and_its_old_url_leads_to_it(study, owner, client_of) -> None:
    _store(study, _row("a", 10.0, 2.0))
    first = _get(study, "a").pk
    conflict_review(conflict=_get(study, "a"), user=owner, decision="reject", note="a shadow")
    _store(study, _row("z", 70.0, 2.0))  # the event is gone (the zone was drawn wrong)
    assert ReviewDecision.objects.unmatched().count() == 1
    _store(study, _row("z", 70.0, 2.0), _row("a2", 10.4, 3.0))  # and back
    back = _get(study, "a2")
    assert (back.review_status, ReviewDecision.objects.get().conflict) == ("rejected", back)
    response = client_of.get(f"/conflicts/{first}/")
    assert (response.status_code, response["Location"]) == (302, f"/conflicts/{back.pk}/")
    # A review still in flight from the old page lands on the event.
    client_of.post(f"/conflicts/{first}/review/", {"decision": "confirm"})
    back.refresh_from_db()
    assert back.review_status == "confirmed"
    # Gone again, then back once more: the first URL still follows the event.
    _store(study, _row("z", 70.0, 2.0))
    _store(study, _row("z", 70.0, 2.0), _row("a3", 10.1, 2.0))
    assert client_of.get(f"/conflicts/{first}/")["Location"] == f"/conflicts/{_get(study, 'a3').pk}/"
    assert _get(study, "a3").review_status == "confirmed"


def test_an_outsider_gets_404_for_a_gone_conflict_and_for_dismissing(study, owner, outsider, south_team) -> None:
    _store(study, _row("a", 10.0, 2.0))
    pk = _get(study, "a").pk
    conflict_review(conflict=_get(study, "a"), user=owner, decision="confirm")
    _store(study)
    client = Client()
    client.force_login(outsider)
    assert client.get(f"/conflicts/{pk}/").status_code == 404
    assert client.post(f"/conflicts/{pk}/review/", {"decision": "reject"}).status_code == 404
    assert client.post(f"/reviews/{ReviewDecision.objects.get().pk}/dismiss/").status_code == 404
    assert ReviewDecision.objects.get().dismissed_at is None
