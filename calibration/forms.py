from __future__ import annotations

from django import forms

from calibration.models import Camera


class SiteForm(forms.Form):
    name = forms.CharField(max_length=200)
    description = forms.CharField(widget=forms.Textarea(attrs={"rows": 2}), required=False)
    cameras = forms.CharField(
        max_length=500,
        required=False,
        help_text="Camera names separated by commas, e.g. 'North pole, South-east, Fisheye'.",
    )
    plan_image = forms.FileField(required=False, help_text="Aerial photo or drawing (PNG/JPEG).")

    def camera_names(self) -> list[str]:
        raw = self.cleaned_data.get("cameras", "")
        return [name.strip() for name in raw.split(",") if name.strip()]


class CameraForm(forms.Form):
    name = forms.CharField(max_length=100)
    lens = forms.ChoiceField(choices=Camera.Lens.choices)


class PlanImageForm(forms.Form):
    plan_image = forms.FileField(help_text="Aerial photo or drawing of the intersection (PNG/JPEG).")


class MultipleFileInput(forms.ClearableFileInput):
    allow_multiple_selected = True


class MultipleFileField(forms.FileField):
    """Several files from one input (Django's documented recipe)."""

    def __init__(self, **kwargs: object) -> None:
        kwargs.setdefault("widget", MultipleFileInput())
        super().__init__(**kwargs)  # type: ignore[arg-type]

    def clean(self, data: object, initial: object = None) -> object:
        single = super().clean
        if isinstance(data, (list, tuple)):
            return [single(item, initial) for item in data]
        return [single(data, initial)] if data else []


class CheckerboardForm(forms.Form):
    """Photos of a printed checkerboard held in front of the camera at many angles."""

    images = MultipleFileField(
        help_text="10–30 sharp photos of the board at many angles and positions, or a short clip of it being moved."
    )
    board = forms.RegexField(
        regex=r"^\s*\d+\s*[x×]\s*\d+\s*$",
        initial="9x6",
        help_text="Inner corners, columns × rows (a board of 10×7 squares has 9×6).",
    )
    square_mm = forms.FloatField(min_value=1.0, initial=25.0, label="Square size (mm)")

    def board_size(self) -> tuple[int, int]:
        cols, rows = self.cleaned_data["board"].lower().replace("×", "x").split("x")
        return int(cols), int(rows)


class IntrinsicsFileForm(forms.Form):
    file = forms.FileField(help_text="OpenCV .yml/.xml (camera_matrix, distortion_coefficients) or .json")


class JSONListField(forms.CharField):
    def to_python(self, value: object) -> object:  # type: ignore[override]
        import json

        text = super().to_python(value)
        if not text:
            return []
        try:
            return json.loads(str(text))
        except json.JSONDecodeError as exc:
            raise forms.ValidationError("Write it as JSON, e.g. [[900, 0, 640], [0, 900, 360], [0, 0, 1]].") from exc


class IntrinsicsValuesForm(forms.Form):
    kind = forms.ChoiceField(choices=Camera.Lens.choices)
    K = JSONListField(help_text="3×3 camera matrix as JSON: [[fx, 0, cx], [0, fy, cy], [0, 0, 1]]")
    dist = JSONListField(required=False, help_text="pinhole: [k1, k2, p1, p2, k3]; fisheye: [k1, k2, k3, k4]")


class SiteImportForm(forms.Form):
    site_file = forms.FileField(help_text="A site file (.json) exported from this tool or written by hand.")
    plan_image = forms.FileField(required=False, help_text="The plan image the site file refers to.")
    name = forms.CharField(required=False, max_length=200, help_text="Leave empty to use the name in the file.")
