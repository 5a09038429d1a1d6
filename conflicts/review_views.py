"""Review actions: one conflict's decision, undo, and the bulk review of a table's filtered selection.

Every action lands on the conflict its URL names (the one on screen), never on a neighbour; only after it
does a confirm, reject or reset move on to the next unreviewed conflict, and only when the reviewer asked to.
The table's filters and order travel in the query string of every action, so "next" follows the table.
"""

from __future__ import annotations

from django.contrib import messages
from django.core.exceptions import ValidationError
from django.http import HttpRequest, HttpResponse, HttpResponseRedirect
from django.http.response import HttpResponseBase
from django.shortcuts import get_object_or_404, render
from django.urls import reverse
from django.views.decorators.http import require_http_methods, require_POST

from accounts.selectors import signed_in_user
from conflicts import selectors as sel
from conflicts.filters import selection_query, table_query
from conflicts.models import Conflict, ReviewDecision
from conflicts.review_context import BULK_BUTTONS, remember
from conflicts.services import BULK_DECISIONS, conflict_review, conflicts_review_bulk, review_undo
from conflicts.views import conflict_or_alias
from video_ingest.selectors import studies_visible_to, study_get

#: Decisions after which the page may move on to the next unreviewed conflict (a type or a note stays).
MOVES_ON = {ReviewDecision.Decision.CONFIRM, ReviewDecision.Decision.REJECT, ReviewDecision.Decision.RESET}
#: Rows the bulk confirmation lists (it counts them all).
BULK_LISTED = 50


def _to_conflict(request: HttpRequest, pk: int) -> HttpResponseRedirect:
    return HttpResponseRedirect(reverse("conflict-detail", args=[pk]) + selection_query(request.GET))


def _said(conflict: Conflict) -> str:
    return f"conflict {conflict.conflict_id} at {sel.clock_label(conflict.study, conflict.t_min_ttc)}"


@require_POST
def conflict_review_view(request: HttpRequest, conflict_pk: int) -> HttpResponseBase:
    """Record a decision on this conflict; then this conflict again, or the table's next unreviewed one."""
    conflict = conflict_or_alias(request, conflict_pk, posting=True)
    if not isinstance(conflict, Conflict):
        return conflict
    moving_on = request.POST.get("then") == "next"  # the checkbox as sent with this action
    if request.POST.get("then_sent"):  # the form always says, so an unchecked box sticks
        remember(request, then=moving_on)
    decision = request.POST.get("decision", "")
    try:
        record = conflict_review(
            conflict=conflict,
            user=signed_in_user(request),
            decision=decision,
            note=request.POST.get("note", ""),
            new_type=request.POST.get("new_type", ""),
        )
    except ValidationError as exc:
        messages.error(request, " ".join(exc.messages))
        return _to_conflict(request, conflict.pk)
    if record.decision != ReviewDecision.Decision.NOTE:
        remember(request, decision=record)
    said = f"{record.get_decision_display()}: {_said(conflict)}."
    following = sel.conflict_neighbours(conflict=conflict, query=table_query(request, conflict.study)[1])
    if record.decision in MOVES_ON and moving_on and following["next_unreviewed"]:
        messages.success(request, f"{said} Now showing the next unreviewed conflict of the table.")
        return _to_conflict(request, int(following["next_unreviewed"]))
    messages.success(request, said)
    return _to_conflict(request, conflict.pk)


@require_POST
def review_undo_view(request: HttpRequest, decision_pk: int) -> HttpResponseBase:
    """Take back a decision (a new decision in the history) and show the conflict it was on."""
    visible = ReviewDecision.objects.filter(study__in=studies_visible_to(user=request.user))
    decision = get_object_or_404(visible.select_related("conflict", "conflict__study", "decided_by"), pk=decision_pk)
    try:
        record = review_undo(decision=decision, user=signed_in_user(request))
    except ValidationError as exc:
        messages.error(request, " ".join(exc.messages))
        if decision.conflict_id is None:
            return HttpResponseRedirect(reverse("study-detail", args=[decision.study_id]))
        return _to_conflict(request, decision.conflict_id)
    conflict = record.conflict
    assert conflict is not None  # an undo is always on the conflict it took back
    remember(request, decision=record)
    now = record.get_decision_display()
    messages.success(request, f"Undone: {decision.get_decision_display().lower()} of {_said(conflict)} ({now}).")
    return _to_conflict(request, conflict.pk)


@require_http_methods(["GET", "POST"])
def conflict_bulk_review(request: HttpRequest, study_id: int) -> HttpResponseBase:
    """Confirm, reject or reset every row of the table's selection (its filters in the query string).

    GET: the confirmation, with the count; POST: done, only while the selection is the one confirmed (its
    count and fingerprint travel with the form, so rows that changed in between are never decided blindly).
    """
    study = study_get(user=request.user, study_id=study_id)
    params = request.POST if request.method == "POST" else request.GET
    decision = params.get("decision", "")
    if decision not in BULK_DECISIONS:
        return HttpResponse("Choose confirm, reject or reset.", status=400, content_type="text/plain; charset=utf-8")
    form, query = table_query(request, study)
    conflicts = list(sel.conflicts_matching(study=study, query=query))
    digest = sel.selection_digest(c.pk for c in conflicts)
    selection = selection_query(request.GET, listing=query.listing)
    back = reverse("conflict-table", args=[study.pk]) + selection
    status = 200
    if request.method == "POST":
        if params.get("count") == str(len(conflicts)) and params.get("digest") == digest:
            try:
                done = conflicts_review_bulk(
                    conflicts=conflicts, user=signed_in_user(request), decision=decision, note=params.get("note", "")
                )
            except ValidationError as exc:
                messages.error(request, " ".join(exc.messages))
            else:
                words = dict(BULK_BUTTONS)[decision]
                messages.success(
                    request, f"{words}: {len(done)} of the {len(conflicts)} rows (the others already were)."
                )
                return HttpResponseRedirect(back)
        else:
            messages.error(
                request,
                f"The selection changed since you confirmed {params.get('count', '?')} rows: it now holds "
                f"{len(conflicts)}. Nothing was recorded; look again and confirm.",
            )
            status = 409
    target = BULK_DECISIONS[ReviewDecision.Decision(decision)]
    return render(
        request,
        "conflicts/bulk_review.html",
        {
            "study": study,
            "site": study.site,
            "form": form,
            "decision": decision,
            "words": dict(BULK_BUTTONS)[decision],
            "count": len(conflicts),
            "changing": sum(c.review_status != target for c in conflicts),
            "digest": digest,
            "rows": sel.conflict_rows(
                study=study, conflicts=conflicts[:BULK_LISTED], results=sel.results_of(study=study)
            ),
            "listed": BULK_LISTED,
            "back": back,
            "selection": selection,
        },
        status=status,
    )
