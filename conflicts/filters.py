"""The conflict table's filters as a form, and the query string that carries them from page to page.

The table, the conflict page (its previous / next), the review actions, the bulk review and the CSV export
all read the same parameters through :class:`ConflictFilterForm`, so a selection means the same everywhere.
"""

from __future__ import annotations

import dataclasses
from typing import Any
from urllib.parse import urlencode

from django import forms
from django.http import HttpRequest, QueryDict

from conflicts import selectors as sel
from conflicts.models import Conflict, type_words

#: The range filters' fields: (query prefix, label, unit, widest bounds).
RANGE_FIELDS = (
    ("ttc", "Min TTC", "s", (0.0, 60.0)),
    ("pet", "PET", "s", (0.0, 60.0)),
    ("max_s", "MaxS", "m/s", (0.0, 100.0)),
    ("delta_s", "ΔS", "m/s", (0.0, 200.0)),
    ("angle", "Angle", "°", (0.0, 180.0)),
)
#: The parameters that say which rows and in what order (not which page of them, nor which list: a conflict's
#: page knows its list).
SELECTION_PARAMS = (
    "sort",
    "conflict_type",
    "severity",
    "zone",
    "review_status",
    "day_type",
    "period",
    "time_from",
    "time_to",
    *(f"{prefix}_{end}" for prefix, *_ in RANGE_FIELDS for end in ("min", "max")),
)


def _range_field(label: str, unit: str, bounds: tuple[float, float], end: str) -> forms.FloatField:
    words = f"{label} {'from' if end == 'min' else 'to'} ({unit})"
    return forms.FloatField(
        required=False,
        min_value=bounds[0],
        max_value=bounds[1],
        label=words,
        widget=forms.NumberInput(attrs={"step": "any", "class": "range-input", "aria-label": words}),
    )


class ConflictFilterForm(forms.Form):
    conflict_type = forms.ChoiceField(required=False, label="Type")
    severity = forms.ChoiceField(required=False, choices=[("", "any"), *Conflict.Severity.choices])
    zone = forms.ChoiceField(required=False, label="Crosswalk / zone")
    review_status = forms.ChoiceField(required=False, label="Review", choices=[("", "any"), *Conflict.Review.choices])
    day_type = forms.ChoiceField(required=False, label="Days", choices=[("", "any"), *((d, d) for d in sel.DAY_TYPES)])
    period = forms.ChoiceField(required=False)
    time_from = forms.TimeField(required=False, label="From", widget=forms.TimeInput(attrs={"type": "time"}))
    time_to = forms.TimeField(required=False, label="To", widget=forms.TimeInput(attrs={"type": "time"}))
    per_page = forms.TypedChoiceField(
        required=False, coerce=int, empty_value=None, label="Rows", choices=[(n, n) for n in (25, 50, 100, 200)]
    )

    def __init__(self, data: QueryDict, *, types: list[str], zones: list[str]) -> None:
        if not data.get("per_page"):
            data = data.copy()
            data["per_page"] = "50"
        super().__init__(data)
        for prefix, label, unit, bounds in RANGE_FIELDS:
            for end in ("min", "max"):
                self.fields[f"{prefix}_{end}"] = _range_field(label, unit, bounds, end)
        choices = {
            "conflict_type": [("", "any"), *((t, type_words(t)) for t in types)],
            "zone": [("", "any"), *((z, z) for z in zones)],
            "period": [("", "any time"), *sel.period_labels().items()],
        }
        for name, options in choices.items():
            field = self.fields[name]
            assert isinstance(field, forms.ChoiceField)
            field.choices = options

    def plain_fields(self) -> list[forms.BoundField]:
        """The fields but the ranges, in order (the template lays the ranges out in pairs)."""
        ranges = {f"{p}_{e}" for p, *_ in RANGE_FIELDS for e in ("min", "max")}
        return [self[name] for name in self.fields if name not in ranges]

    def range_pairs(self) -> list[tuple[str, forms.BoundField, forms.BoundField]]:
        """(label, from field, to field) of each range filter."""
        return [(f"{label} ({unit})", self[f"{p}_min"], self[f"{p}_max"]) for p, label, unit, _ in RANGE_FIELDS]

    def query(self, sort: str) -> sel.ConflictQuery:
        self.is_valid()  # invalid fields are left out of cleaned_data and shown as errors
        values = {k: v for k, v in self.cleaned_data.items() if k != "per_page" and v not in (None, "")}
        return sel.ConflictQuery(**values, sort=sort.lstrip("-"), descending=sort.startswith("-"))


def listing_of(request: HttpRequest) -> str:
    """The list asked for (``?listing=``): conflict (the default), needs_look or overlap."""
    value = request.GET.get("listing", Conflict.Listing.CONFLICT)
    return value if value in Conflict.Listing.values else Conflict.Listing.CONFLICT


def sort_of(params: QueryDict) -> str:
    """The table's order (``?sort=ttc``, ``-ttc`` descending); time when unknown."""
    sort = params.get("sort", "time")
    return sort if sort.lstrip("-") in sel.SORTS else "time"


def table_query(request: HttpRequest, study: Any) -> tuple[ConflictFilterForm, sel.ConflictQuery]:
    """The filters, order and list of the request's query string, as the table reads them."""
    form = ConflictFilterForm(request.GET, **sel.conflict_filter_choices(study=study))
    query = dataclasses.replace(form.query(sort_of(request.GET)), listing=listing_of(request))
    return form, query


def selection_query(params: QueryDict, *, listing: str = Conflict.Listing.CONFLICT) -> str:
    """The query string of the rows a table shows (filters, order; no page), ``?…`` or ``""``; ``listing``: of
    that list (the conflict list is the default, so it is not named)."""
    pairs = sorted((k, v) for k in SELECTION_PARAMS for v in params.getlist(k) if v != "")
    if listing != Conflict.Listing.CONFLICT:
        pairs = sorted([*pairs, ("listing", listing)])
    return "?" + urlencode(pairs) if pairs else ""
