"""The calibration checklist (lens → plan scale → pairs → zones → regions of interest), the RMS of an imported
homography, and the plan's rotation, against the database."""

from __future__ import annotations

import numpy as np
import pytest
from django.core.exceptions import ValidationError

from calibration import workbench_services as cams
from calibration.checklist import camera_checklist, metres_text, site_checklists
from calibration.models import Camera
from calibration.plan_view import north_in_image_deg, plan_view
from calibration.services import site_import, site_plan_rotation_set, zone_save
from core.geometry.plan import pixel_to_plan_from_latlon
from tests.image_factory import _png
from tests.scene_factory import HEIGHT, PLAN_POINTS, WIDTH, K, project, true_homography

pytestmark = pytest.mark.django_db

NORTH_UP = [[0.05, 0.0, 0.0], [0.0, -0.05, 15.0], [0.0, 0.0, 1.0]]


def _pairs(n: int = 8, noise_px: float = 0.0) -> list[dict]:
    image = project(PLAN_POINTS[:n]) + np.random.default_rng(3).normal(0, noise_px, (n, 2))
    return [{"image": i.tolist(), "plan": p.tolist()} for i, p in zip(image, PLAN_POINTS[:n], strict=True)]


@pytest.fixture
def camera(site) -> Camera:
    camera = site.cameras.get(name="cam1")
    camera.image_width, camera.image_height = WIDTH, HEIGHT
    camera.save()
    return camera


def _states(camera: Camera) -> dict[str, str]:
    return {step.key: step.state for step in camera_checklist(camera=camera).steps}


def test_a_new_camera_has_every_step_to_do_in_the_guided_order(camera: Camera) -> None:
    checklist = camera_checklist(camera=camera)
    assert [step.key for step in checklist.steps] == ["lens", "scale", "pairs", "zones", "roi"]
    assert _states(camera) == {"lens": "fine", "scale": "todo", "pairs": "todo", "zones": "todo", "roi": "fine"}
    assert checklist.step("scale").fix_url.endswith(f"/sites/{camera.site_id}/#plan-form")  # no plan image yet
    assert checklist.step("lens").fix_url == f"/cameras/{camera.pk}/calibrate/#intrinsics"
    assert "whole frame" in checklist.step("roi").detail.lower()
    assert checklist.left == 3


def test_a_fisheye_without_its_lens_correction_is_missing_and_with_it_names_its_source(camera: Camera) -> None:
    camera.lens = Camera.Lens.FISHEYE
    camera.save()
    lens = camera_checklist(camera=camera).step("lens")
    assert (lens.state, lens.fix_label) == ("todo", "Correct the lens")
    assert "fisheye" in lens.detail
    cams.camera_intrinsics_from_values(camera=camera, K=K.tolist(), dist=[0.01, 0, 0, 0], kind="fisheye")
    lens = camera_checklist(camera=camera).step("lens")
    assert lens.state == "done"
    assert "entered by hand" in lens.detail


def test_four_pairs_are_an_exact_fit_with_no_check_and_eight_give_an_rms(camera: Camera) -> None:
    cams.camera_pairs_update(camera=camera, pairs=_pairs(3))
    assert camera_checklist(camera=camera).step("pairs").state == "todo"
    outcome = cams.camera_pairs_update(camera=camera, pairs=_pairs(4))
    assert outcome.exact and outcome.as_dict()["exact"] is True
    checklist = camera_checklist(camera=camera)
    assert checklist.step("pairs").state == "check"
    assert "exact fit, no check possible" in checklist.step("pairs").detail.lower()
    assert checklist.fit_summary == "homography from 4 pairs: exact fit, no check possible"
    outcome = cams.camera_pairs_update(camera=camera, pairs=_pairs(8, noise_px=1.0))
    assert not outcome.exact
    checklist = camera_checklist(camera=camera)
    assert checklist.step("pairs").state == "done"
    assert checklist.fit_summary == f"homography from 8 pairs, RMS {metres_text(outcome.rms_m)}"


def test_the_scale_zones_and_regions_of_interest_steps_follow_what_is_saved(site, camera: Camera) -> None:
    site.plan_image.save("plan.png", _png(), save=True)
    assert camera_checklist(camera=camera).step("scale").fix_url.endswith("#step-scale")
    site.plan_pixel_to_plan = NORTH_UP
    site.save()
    zone_save(site=site, name="EB", kind="approach", polygon=[[0, 0], [5, 0], [5, 3]])
    cams.camera_rois_set(camera=camera, rois=[[[0, 300], [768, 300], [768, 576]]])
    camera.refresh_from_db()
    checklist = camera_checklist(camera=camera)
    assert {s.key: s.state for s in checklist.steps} | {"pairs": "-"} == {
        "lens": "fine", "scale": "done", "pairs": "-", "zones": "done", "roi": "done",
    }  # fmt: skip
    assert checklist.step("scale").detail == "5.00 cm per plan pixel."
    assert "1 zone(s)" in checklist.step("zones").detail
    assert [c.camera_name for c in site_checklists(site=site)] == ["cam1", "cam2", "cam3"]


def test_an_imported_homography_gets_its_rms_over_the_imported_pairs(south_team) -> None:
    # The demo's site file comes with each camera's own H: the site page had no RMS to show for it.
    pairs = _pairs(8, noise_px=1.0)
    entry = {"name": "c", "image_size": [WIDTH, HEIGHT], "point_pairs": pairs, "H": true_homography().tolist()}
    data = {"name": "Imported", "cameras": [entry]}
    camera = site_import(team=south_team, data=data).cameras.get()
    assert camera.homography_rms_m is not None
    assert 0.001 < camera.homography_rms_m < 0.2
    exact = site_import(team=south_team, data={**data, "name": "Exact", "cameras": [
        {**data["cameras"][0], "point_pairs": _pairs(8)}
    ]}).cameras.get()  # fmt: skip
    assert exact.homography_rms_m == pytest.approx(0.0, abs=1e-6)


def test_a_sub_centimetre_rms_is_not_shown_as_zero_metres() -> None:
    assert metres_text(0.0001) == "0.1 mm"
    assert metres_text(0.123) == "0.12 m"


def test_north_is_found_from_the_plan_scale_and_the_rotation_turns_it(site) -> None:
    assert north_in_image_deg(NORTH_UP) == 0.0
    assert north_in_image_deg(None) is None
    # Two points due east of each other on the ground but one above the other in the image: north is to the left.
    turned = pixel_to_plan_from_latlon([100, 300], [100, 100], (45.0, -73.0), (45.0, -72.999))
    assert north_in_image_deg(turned) == pytest.approx(270.0, abs=0.2)
    site.plan_pixel_to_plan = turned.tolist()
    site.save()
    assert plan_view(site).north_up_deg == pytest.approx(90.0, abs=0.2)
    site_plan_rotation_set(site=site, rotation_deg="-30")
    site.refresh_from_db()
    assert site.plan_rotation_deg == 330.0
    assert plan_view(site).north_deg == pytest.approx(240.0, abs=0.2)
    site_plan_rotation_set(site=site, north_up=True)
    site.refresh_from_db()
    assert plan_view(site).north_deg == pytest.approx(0.0, abs=0.2) or plan_view(site).north_deg == pytest.approx(
        360.0, abs=0.2
    )


@pytest.mark.parametrize("value", ["", None, "east", "nan", [90]])
def test_a_rotation_that_is_not_a_number_is_refused_and_nothing_saved(site, value) -> None:
    site_plan_rotation_set(site=site, rotation_deg=45)
    with pytest.raises(ValidationError):
        site_plan_rotation_set(site=site, rotation_deg=value)
    site.refresh_from_db()
    assert site.plan_rotation_deg == 45.0


def test_north_up_needs_the_plan_scale(site) -> None:
    with pytest.raises(ValidationError, match="scale"):
        site_plan_rotation_set(site=site, north_up=True)
