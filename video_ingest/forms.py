from __future__ import annotations

import datetime as dt
from typing import Any, cast

from django import forms

from video_ingest.inputs import MAX_DRIFT_S_PER_H
from video_ingest.models import Clip, Study


class StudyForm(forms.Form):
    name = forms.CharField(max_length=200)
    recorded_on = forms.DateField(
        initial=dt.date.today,
        widget=forms.DateInput(attrs={"type": "date"}),
        help_text="Date the recording started.",
    )
    start_time = forms.TimeField(
        initial=dt.time(7, 0),
        widget=forms.TimeInput(attrs={"type": "time"}),
        help_text="Local time the recording started.",
    )
    notes = forms.CharField(widget=forms.Textarea(attrs={"rows": 2}), required=False, max_length=10_000)


class _ClipChoice(forms.ModelChoiceField):
    """A study's clip by camera, file and the drift it has now."""

    def label_from_instance(self, obj: Any) -> str:
        return f"{obj.camera.name}: {obj.original_name} (now {obj.clock_drift_s_per_h:g} s/h)"


class ClipDriftForm(forms.Form):
    """A clip's clock drift typed by hand on the study page (s per hour of recording; docs/clock-offsets.md): which
    clip of the study, and its drift, a finite number within ±``MAX_DRIFT_S_PER_H``. A text box, not a number box,
    so that the browser sends what was typed and the page says what is wrong with it in its own words."""

    clip = _ClipChoice(
        queryset=Clip.objects.none(),
        empty_label=None,
        error_messages={"invalid_choice": "Choose one of this study's clips (that one is not in it any more)."},
    )
    drift_s_per_h = forms.FloatField(
        label="Clock drift (s/h)",
        min_value=-MAX_DRIFT_S_PER_H,
        max_value=MAX_DRIFT_S_PER_H,
        widget=forms.TextInput(attrs={"inputmode": "decimal", "size": 8, "autocomplete": "off"}),
        error_messages={
            "required": "Type the clip's clock drift in seconds per hour (0 for a clock that keeps time).",
            "invalid": "Give the drift as a number of seconds per hour with a decimal point, e.g. 1.5 or -0.8 "
            "(not NaN or infinity).",
            "min_value": f"A clock drift is within ±{MAX_DRIFT_S_PER_H:g} s/h; more than that is a wrong frame rate, "
            "not a drifting clock.",
            "max_value": f"A clock drift is within ±{MAX_DRIFT_S_PER_H:g} s/h; more than that is a wrong frame rate, "
            "not a drifting clock.",
        },
        help_text="Seconds the clip's clock loses per hour of recording (negative: gains), within "
        f"±{MAX_DRIFT_S_PER_H:g}; frame f is stamped offset + f / fps × (1 + drift / 3600).",
    )

    def __init__(self, *args: Any, study: Study, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        clips = Clip.objects.filter(study=study).select_related("camera").order_by("camera__name", "start_offset_s")
        cast(_ClipChoice, self.fields["clip"]).queryset = clips
