"""What the conflict page's review card needs beside the conflict: the reviewer's "then open the next
unreviewed" preference, the last action they may undo, and the keyboard shortcuts it lists.

The preference and the last action live in the reviewer's session: they belong to the person at the screen,
not to the conflict, and they must survive the redirect after each action (the checkbox used to come back
checked after every action, so an unchecked "next" did not stick).
"""

from __future__ import annotations

from typing import Any

from django.http import HttpRequest

from conflicts.models import Conflict, ReviewDecision
from conflicts.services import next_undoable, undoable

#: Session keys: the "then open the next unreviewed" preference (bool), and the reviewer's last decision (pk).
NEXT_KEY = "review.then_next"
LAST_KEY = "review.last_decision"

#: The bulk review's buttons on the table: (decision, words).
BULK_BUTTONS = (("confirm", "Confirm"), ("reject", "Reject"), ("reset", "Reset to not reviewed"))

#: The page's keyboard shortcuts, as the review card lists them (static/js/review.js binds them).
SHORTCUTS = (
    ("c", "confirm"),
    ("r", "reject"),
    ("0", "reset to not reviewed"),
    ("u", "undo the last action"),
    ("[ / ]", "previous / next in the table"),
    ("n", "next unreviewed"),
    ("Space", "play / pause the videos"),
    ("← / →", "one frame back / forward"),
    ("f", "enlarge the first camera (Esc: back)"),
)


def then_next(request: HttpRequest) -> bool:
    """The reviewer's preference: open the next unreviewed conflict after confirm, reject or reset (default on)."""
    return bool(request.session.get(NEXT_KEY, True))


def remember(request: HttpRequest, *, then: bool | None = None, decision: ReviewDecision | None = None) -> None:
    """Keep the preference the form sent and the decision just made, for the next page."""
    if then is not None:
        request.session[NEXT_KEY] = then
    if decision is not None:
        request.session[LAST_KEY] = decision.pk


def last_undoable(request: HttpRequest, conflict: Conflict) -> ReviewDecision | None:
    """The decision an Undo takes back here: the reviewer's last one (on whichever conflict: auto-next has moved
    on) while nothing changed its conflict since; else this conflict's newest change not undone yet."""
    pk = request.session.get(LAST_KEY)
    if not isinstance(pk, int):
        return next_undoable(conflict)
    # The conflict on screen is one the user may see; a decision of its study is too.
    mine = (
        ReviewDecision.objects.filter(pk=pk, study_id=conflict.study_id)
        .select_related("conflict", "decided_by")
        .first()
    )
    if mine is not None and undoable(mine):
        return mine
    return next_undoable(conflict)


def review_context(request: HttpRequest, conflict: Conflict) -> dict[str, Any]:
    """The review card's context: ``then_next``, ``undo`` (a decision or None) and ``shortcuts``."""
    return {"then_next": then_next(request), "undo": last_undoable(request, conflict), "shortcuts": SHORTCUTS}
