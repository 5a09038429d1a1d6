"""In Chromium: review actions land on the conflict on screen, undo and reset, bulk review of a filtered
selection, and previous / next that follow the table's filters and order (issue 17, item 1)."""

from __future__ import annotations

import pytest

from conflicts.models import Conflict, ReviewDecision
from tests.browser.actions import log_in
from tests.results_factory import CID, build_results

pytestmark = [pytest.mark.browser, pytest.mark.django_db(transaction=True)]


@pytest.fixture
def analysed(study, north_team):
    build_results(study)
    return study


@pytest.fixture
def errors(page) -> list[str]:
    found: list[str] = []
    page.on("pageerror", lambda error: found.append(str(error)))
    return found


def _pk(study, number: int) -> int:
    return Conflict.objects.get(study=study, conflict_id=CID[number]).pk


def _state(study, number: int) -> tuple[str, str]:
    c = Conflict.objects.get(study=study, conflict_id=CID[number])
    return c.review_status, c.conflict_type


def test_every_action_lands_on_the_conflict_shown_with_auto_next_on_and_off(page, owner, analysed, errors) -> None:
    one, two, three = (_pk(analysed, n) for n in (1, 2, 3))
    log_in(page, owner.username)
    page.goto(f"/conflicts/{one}/")
    assert page.is_checked("#review-then"), "auto-next is on at first"
    assert "c" in page.locator("#review-confirm kbd").inner_text()
    assert page.locator("#shortcuts kbd").count() >= 8, "the shortcuts are listed"
    # Auto-next on: reject lands on conflict 1, then the page shows the next unreviewed (2).
    page.click("#review-reject")
    page.wait_for_url(f"**/conflicts/{two}/")
    assert _state(analysed, 1) == ("rejected", "pedestrian")
    # Change type never moves on, and lands on the conflict on screen (2), not on 1.
    page.select_option("#review-type", "crossing")
    page.click("#review-retype")
    page.wait_for_url(f"**/conflicts/{two}/")
    page.locator(".messages li:has-text('Type changed')").wait_for()
    assert _state(analysed, 2) == ("unreviewed", "crossing")
    assert _state(analysed, 1) == ("rejected", "pedestrian")
    # Auto-next off: the choice sticks across actions, reloads and navigation.
    page.uncheck("#review-then")
    page.click("#review-confirm")
    page.wait_for_url(f"**/conflicts/{two}/")
    page.locator("#review-status:has-text('Confirmed')").wait_for()
    assert not page.is_checked("#review-then")
    page.reload()
    assert not page.is_checked("#review-then")
    page.click("#nav-next")
    page.wait_for_url(f"**/conflicts/{three}/")
    assert not page.is_checked("#review-then")
    page.keyboard.press("r")  # the shortcut acts on the conflict on screen and stays there
    page.locator("#review-status:has-text('Rejected')").wait_for()
    assert page.url.endswith(f"/conflicts/{three}/")
    assert _state(analysed, 3)[0] == "rejected"
    assert [_state(analysed, n)[0] for n in (1, 2)] == ["rejected", "confirmed"]
    assert not errors


def test_undo_and_reset_are_new_decisions_in_the_history(page, owner, analysed, errors) -> None:
    one, two = _pk(analysed, 1), _pk(analysed, 2)
    log_in(page, owner.username)
    page.goto(f"/conflicts/{one}/")
    assert page.locator("#review-undo").count() == 0, "nothing to undo yet"
    page.keyboard.press("c")  # confirmed by accident; auto-next moves on to conflict 2
    page.wait_for_url(f"**/conflicts/{two}/")
    assert _state(analysed, 1)[0] == "confirmed"
    assert CID[1] in page.locator("#undo-what").inner_text(), "the undo names the conflict it takes back"
    page.keyboard.press("u")
    page.wait_for_url(f"**/conflicts/{one}/")
    page.locator("#review-status:has-text('Not reviewed')").wait_for()
    assert _state(analysed, 1)[0] == "unreviewed"
    history = page.locator("#review-history tr.decision")
    assert history.count() == 2, "the confirm and its undo are both kept"
    assert "Undo of" in history.first.inner_text()
    decisions = list(ReviewDecision.objects.filter(conflict_id=one).order_by("decided_at", "id"))
    assert [d.decision for d in decisions] == ["confirm", "reset"]
    assert decisions[1].undoes_id == decisions[0].pk
    # Reset to not reviewed: a decision of its own.
    page.uncheck("#review-then")
    page.click("#review-reject")
    page.locator("#review-status:has-text('Rejected')").wait_for()
    page.click("#review-reset")
    page.locator("#review-status:has-text('Not reviewed')").wait_for()
    assert page.locator("#review-reset").is_disabled()
    assert [d.decision for d in ReviewDecision.objects.filter(conflict_id=one).order_by("decided_at", "id")] == [
        "confirm",
        "reset",
        "reject",
        "reset",
    ]
    assert not errors


def test_previous_and_next_follow_the_tables_filter_and_sort_and_the_tab_keeps_them(
    page, owner, analysed, errors
) -> None:
    one, two, three = (_pk(analysed, n) for n in (1, 2, 3))
    log_in(page, owner.username)
    page.goto(f"/studies/{analysed.pk}/conflicts/?sort=-ttc")
    assert page.locator("#conflict-table td.conflict-ttc").all_inner_texts() == ["1.40", "1.30", "0.80"]
    page.locator("#conflict-table tr.conflict-row a.conflict-link").first.click()
    page.wait_for_url(f"**/conflicts/{three}/?sort=-ttc")
    assert page.locator("#nav-previous").count() == 0
    assert "1 of 3" in page.locator("#back-to-table").inner_text()
    page.click("#nav-next")
    page.wait_for_url(f"**/conflicts/{two}/?sort=-ttc")
    page.keyboard.press("]")
    page.wait_for_url(f"**/conflicts/{one}/?sort=-ttc")
    assert page.locator("#nav-next").count() == 0, "the last of the table's order"
    page.click("#tab-conflicts")
    page.wait_for_url("**/conflicts/?sort=-ttc")
    assert page.locator("#conflict-table td.conflict-ttc").all_inner_texts() == ["1.40", "1.30", "0.80"]
    # The table's filters (a review status and a TTC range): the next unreviewed follows them.
    page.goto(f"/studies/{analysed.pk}/conflicts/?review_status=unreviewed&ttc_min=1.0")
    assert page.locator("#conflict-table tr.conflict-row").count() == 2
    page.locator("#conflict-table tr.conflict-row a.conflict-link").first.click()
    page.wait_for_url(f"**/conflicts/{two}/**")
    assert "1 of 2" in page.locator("#back-to-table").inner_text()
    page.click("#review-reject")  # auto-next: the next unreviewed of this table (3), never conflict 1
    page.wait_for_url(f"**/conflicts/{three}/**")
    assert "ttc_min=1.0" in page.url and "review_status=unreviewed" in page.url
    assert "1 of 1" in page.locator("#back-to-table").inner_text(), "2 left the unreviewed table"
    assert _state(analysed, 2)[0] == "rejected" and _state(analysed, 1)[0] == "unreviewed"
    assert not errors


def test_bulk_review_of_a_filtered_selection_shows_the_count_and_asks_first(page, owner, analysed, errors) -> None:
    log_in(page, owner.username)
    page.goto(f"/studies/{analysed.pk}/conflicts/")
    page.fill("#conflict-filters input[name=ttc_max]", "1.35")
    page.click("#conflict-filters button[type=submit]")
    page.wait_for_url("**ttc_max=1.35**")
    assert page.locator("#conflict-table tr.conflict-row").count() == 2
    page.click("#bulk-reject")
    page.wait_for_url("**/conflicts/review/**")
    assert page.locator("#bulk-count strong").first.inner_text() == "2"
    assert page.locator("#bulk-rows tr.conflict-row").count() == 2
    assert [_state(analysed, n)[0] for n in (1, 2, 3)] == ["unreviewed"] * 3, "nothing before the confirmation"
    page.fill("#bulk-form textarea[name=note]", "parked cars, not conflicts")
    page.click("#bulk-submit")
    page.wait_for_url("**/conflicts/?**ttc_max=1.35**")
    page.locator(".messages li:has-text('2 of the 2 rows')").wait_for()
    assert [_state(analysed, n)[0] for n in (1, 2, 3)] == ["rejected", "rejected", "unreviewed"]
    assert ReviewDecision.objects.filter(note="parked cars, not conflicts").count() == 2
    assert page.locator("#conflict-table .conflict-review").all_inner_texts() == ["Rejected", "Rejected"]
    assert not errors
