"""The calibration checklist: for each camera, the steps in the order they are best done (lens → plan scale →
pairs → zones → regions of interest), each step's state and where it is fixed.

Read-only: it looks at what is saved (and fits the saved pairs, as the workbench shows them) and changes
nothing. The site page shows one row per camera; the workbench shows its camera's list at the top and asks
for it again (``/api/cameras/<id>/checklist``) after each change it saves.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field, replace
from typing import Literal

from django.urls import reverse

from calibration.models import Camera, Site
from calibration.pairs_services import PairsOutcome, camera_pairs_state
from calibration.services import camera_model_of
from core.geometry.plan import metres_per_pixel

#: done: nothing left to do; todo: needed before the analysis is right; check: done, but look again (a problem
#: or no way to check it); fine: nothing is needed (a pinhole without lens correction, the whole frame).
State = Literal["done", "todo", "check", "fine"]

STATE_LABELS: dict[str, str] = {"done": "done", "todo": "to do", "check": "check", "fine": "not needed"}


@dataclass(frozen=True)
class Step:
    """One step: ``key`` (lens, scale, pairs, zones, roi), its title, state, one sentence saying what is
    there (or missing), and the link (with its words) to where it is done."""

    key: str
    title: str
    state: State
    detail: str
    fix_url: str
    fix_label: str

    @property
    def state_label(self) -> str:
        return STATE_LABELS[self.state]


@dataclass(frozen=True)
class CameraChecklist:
    camera_id: int
    camera_name: str
    steps: list[Step]
    fit_summary: str  # the fit in a few words (:func:`fit_text`)
    camera: Camera | None = field(default=None, compare=False, repr=False)  # for the pages; not in as_dict

    @property
    def left(self) -> int:
        """How many steps are still to do."""
        return sum(step.state == "todo" for step in self.steps)

    def step(self, key: str) -> Step:
        return next(step for step in self.steps if step.key == key)

    def as_dict(self) -> dict[str, object]:
        return {
            "camera_id": self.camera_id,
            "camera_name": self.camera_name,
            "left": self.left,
            "fit_summary": self.fit_summary,
            "steps": [asdict(step) | {"state_label": step.state_label} for step in self.steps],
        }


def metres_text(value: float) -> str:
    """A plan distance for a person: metres to the centimetre, under a centimetre in millimetres (so a
    sub-millimetre RMS does not read as ``0.00 m``, the look of an exact fit)."""
    if value >= 0.01:
        return f"{value:.2f} m"
    return f"{value * 1000:.1f} mm"


def fit_text(fit: PairsOutcome) -> str:
    """The fit in a few words, as the site page's camera table prints it: the model and its RMS error, or
    that an exact fit (4 pairs) has no check, or how many pairs there are when nothing is fitted."""
    n = len(fit.pairs)
    if fit.rms_m is None:
        return f"{n} pair(s), no fit"
    model = "camera pose" if fit.model == "pose" else "homography"
    if fit.exact:
        return f"{model} from {sum(fit.inliers)} pairs: exact fit, no check possible"
    return f"{model} from {n} pairs, RMS {metres_text(fit.rms_m)}"


def _lens(camera: Camera, url: str) -> Step:
    fix = f"{url}#intrinsics"
    model = camera_model_of(camera)
    if model is not None:
        source = camera.intrinsics_source or "source not recorded"
        rms = f", RMS {camera.intrinsics_rms_px:.2f} px" if camera.intrinsics_rms_px else ""
        return Step("lens", "Lens", "done", f"{model.kind} correction set ({source}{rms}).", fix, "Change")
    if camera.K is not None:  # values saved before the frame size was known
        return Step("lens", "Lens", "check", "Values saved, but the frame size is not known yet.", fix, "Check")
    if camera.lens == Camera.Lens.FISHEYE:
        return Step(
            "lens",
            "Lens",
            "todo",
            "Missing: a fisheye's image is bent; without its lens correction every position is off.",
            fix,
            "Correct the lens",
        )
    return Step(
        "lens", "Lens", "fine", "None needed: a standard lens is taken as an ideal pinhole.", fix, "Correct it anyway"
    )


def _scale(site: Site, url: str, site_url: str) -> Step:
    if not site.plan_image:
        return Step("scale", "Plan scale", "todo", "No plan image yet.", f"{site_url}#plan-form", "Upload the plan")
    fix = f"{url}#step-scale"
    if site.plan_pixel_to_plan is None:
        return Step("scale", "Plan scale", "todo", "Not set: click two points on the plan.", fix, "Set the scale")
    cm = metres_per_pixel(site.plan_pixel_to_plan) * 100
    return Step("scale", "Plan scale", "done", f"{cm:.2f} cm per plan pixel.", fix, "Change")


def _pairs(fit: PairsOutcome, url: str) -> Step:
    fix = f"{url}#pairs"
    n = len(fit.pairs)
    if fit.rms_m is None:
        return Step("pairs", "Point pairs", "todo", fit.message or f"{n} pair(s), no fit.", fix, "Add pairs")
    problems = list(fit.warnings)
    left_out = n - sum(fit.inliers)
    if left_out:
        problems.insert(0, f"{left_out} pair(s) left out as outliers.")
    if fit.exact:
        detail = (
            f"Exact fit, no check possible ({sum(fit.inliers)} pairs): it passes through every pair, so its "
            "error says nothing; add pairs (8 or more, spread out) to measure it."
        )
        # The fit's own four-pair warning says the same (core.geometry.pose drops it the same way).
        problems = [p for p in problems if not p.startswith("Only 4 pairs")]
        return Step("pairs", "Point pairs", "check", " ".join([detail, *problems]), fix, "Add pairs")
    detail = f"{fit_text(fit)}."
    return Step("pairs", "Point pairs", "check" if problems else "done", " ".join([detail, *problems]), fix, "Open")


def _zones(site: Site, url: str) -> Step:
    fix = f"{url}#step-zones"
    zones = list(site.zones.all())
    if not zones:
        return Step("zones", "Zones", "todo", "None yet: draw the crosswalks and approaches on the plan.", fix, "Draw")
    kinds = sorted({zone.get_kind_display().lower() for zone in zones})
    return Step("zones", "Zones", "done", f"{len(zones)} zone(s) on the site's plan: {', '.join(kinds)}.", fix, "Edit")


def _roi(camera: Camera, url: str) -> Step:
    fix = f"{url}#step-roi"
    if camera.rois:
        return Step("roi", "Regions of interest", "done", f"{len(camera.rois)} region(s) set.", fix, "Edit")
    return Step("roi", "Regions of interest", "fine", "Whole frame: detections anywhere in it are kept.", fix, "Draw")


@dataclass(frozen=True)
class SiteSteps:
    """The steps that are the site's rather than a camera's (the plan scale, the zones), worked out once per
    site (:func:`site_steps`), so the site page asks for its zones once, not once per camera. Their links to
    the workbench are kept as anchors (``#step-zones``); :meth:`on` puts one camera's workbench before them."""

    scale: Step
    zones: Step

    def on(self, url: str) -> tuple[Step, Step]:
        """The scale and zones steps, linking to the workbench at ``url``."""
        scale, zones = (
            replace(step, fix_url=f"{url}{step.fix_url}") if step.fix_url.startswith("#") else step
            for step in (self.scale, self.zones)
        )
        return scale, zones


def site_steps(site: Site) -> SiteSteps:
    """The plan scale and zones steps of ``site`` (one zones query)."""
    site_url = reverse("site-detail", args=[site.pk])
    return SiteSteps(_scale(site, "", site_url), _zones(site, ""))


def camera_checklist(
    *, camera: Camera, fit: PairsOutcome | None = None, shared: SiteSteps | None = None
) -> CameraChecklist:
    """The five steps of ``camera``; ``fit`` is the fit of its saved pairs and ``shared`` its site's steps
    (:func:`site_steps`) when the caller has them already."""
    url = reverse("camera-workbench", args=[camera.pk])
    fit = fit if fit is not None else camera_pairs_state(camera=camera)
    scale, zones = (shared if shared is not None else site_steps(camera.site)).on(url)
    steps = [_lens(camera, url), scale, _pairs(fit, url), zones, _roi(camera, url)]
    return CameraChecklist(camera.pk, camera.name, steps, fit_text(fit), camera)


def site_checklists(*, site: Site) -> list[CameraChecklist]:
    """The checklist of every camera of ``site``, in the site's camera order (the site's steps once)."""
    shared = site_steps(site)
    return [camera_checklist(camera=camera, shared=shared) for camera in site.cameras.select_related("site")]
