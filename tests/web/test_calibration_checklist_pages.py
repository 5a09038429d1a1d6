"""The calibration pages through Django's test client: the checklist on the site page and at the top of the
workbench, the fit's RMS (or "exact fit") on the site page, the lens section before the pair table, the
"by hand" fields filled, the labelled overlay slider, and the plan's rotation form."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest
from django.test import Client

from calibration import workbench_services as cams
from calibration.models import Camera
from calibration.services import site_import
from tests.image_factory import _png
from tests.scene_factory import HEIGHT, PLAN_POINTS, WIDTH, project, true_homography

pytestmark = pytest.mark.django_db


@pytest.fixture
def client_of(owner) -> Client:
    client = Client()
    client.force_login(owner)
    return client


def _pairs(n: int, noise_px: float = 0.0) -> list[dict]:
    image = project(PLAN_POINTS[:n]) + np.random.default_rng(5).normal(0, noise_px, (n, 2))
    return [{"image": i.tolist(), "plan": p.tolist()} for i, p in zip(image, PLAN_POINTS[:n], strict=True)]


@pytest.fixture
def camera(site) -> Camera:
    camera = site.cameras.get(name="cam1")
    camera.image_width, camera.image_height = WIDTH, HEIGHT
    camera.save()
    return camera


def _row(html: str, camera: Camera, table: str) -> str:
    body = html.split(f'id="{table}"', 1)[1].split("</table>", 1)[0]
    return body.split(f'data-camera="{camera.pk}"', 1)[1].split("</tr>", 1)[0]


def test_the_site_page_lists_each_cameras_steps_with_their_state_and_link(client_of, site, camera) -> None:
    cams.camera_pairs_update(camera=camera, pairs=_pairs(4))
    html = client_of.get(f"/sites/{site.pk}/").content.decode()
    row = _row(html, camera, "checklist-table")
    steps = re.findall(r'data-step="(\w+)" data-state="(\w+)"', row)
    assert steps == [("lens", "fine"), ("scale", "todo"), ("pairs", "check"), ("zones", "todo"), ("roi", "fine")]
    assert f'href="/cameras/{camera.pk}/calibrate/#pairs"' in row
    assert f'href="/sites/{site.pk}/#plan-form"' in row  # no plan image yet: upload it on this page
    # The camera table: an exact fit is not an "RMS 0.00 m".
    fit = _row(html, camera, "camera-table")
    assert "exact fit, no check possible" in fit
    assert "RMS 0.00" not in fit


def test_the_site_page_prints_an_imported_homographys_rms(client_of, north_team) -> None:
    pairs = _pairs(8, noise_px=1.0)
    entry = {"name": "c", "image_size": [WIDTH, HEIGHT], "point_pairs": pairs, "H": true_homography().tolist()}
    site = site_import(team=north_team, data={"name": "Imported", "cameras": [entry]})
    camera = site.cameras.get()
    html = client_of.get(f"/sites/{site.pk}/").content.decode()
    fit = _row(html, camera, "camera-table")
    assert re.search(r"homography from 8 pairs, RMS \d+\.\d+ (m|mm)", fit), fit


def test_the_workbench_starts_with_the_checklist_and_the_lens_before_the_pairs(client_of, camera) -> None:
    camera.lens = Camera.Lens.FISHEYE
    camera.save()
    html = client_of.get(f"/cameras/{camera.pk}/calibrate/").content.decode()
    checklist, lens, pairs = (html.index(s) for s in ('id="checklist"', 'id="intrinsics"', 'id="pair-table"'))
    assert checklist < lens < pairs
    assert re.search(r'<details class="card" id="intrinsics" open>', html)  # a fisheye's lens is missing: open
    assert re.search(r'data-step="lens" data-state="todo"', html)
    data = json.loads(html.split('id="workbench-data" type="application/json">', 1)[1].split("</script>", 1)[0])
    assert [s["key"] for s in data["checklist"]["steps"]] == ["lens", "scale", "pairs", "zones", "roi"]


def test_the_by_hand_fields_show_the_current_values_and_the_slider_has_a_label(client_of, camera) -> None:
    K = [[600.0, 0.0, 384.0], [0.0, 610.0, 288.0], [0.0, 0.0, 1.0]]
    cams.camera_intrinsics_from_values(camera=camera, K=K, dist=[-0.1, 0.01, 0.0, 0.0, 0.0], kind="pinhole")
    html = client_of.get(f"/cameras/{camera.pk}/calibrate/").content.decode()
    k_field = re.search(r'<input type="text" name="K" value="([^"]*)"', html)
    assert k_field and json.loads(k_field.group(1).replace("&quot;", '"')) == K
    dist_field = re.search(r'<input type="text" name="dist" value="([^"]*)"', html)
    assert dist_field and json.loads(dist_field.group(1)) == [-0.1, 0.01, 0.0, 0.0, 0.0]
    assert '<label for="overlay-opacity">' in html
    assert 'details class="card" id="intrinsics">' in html  # set: folded away


def test_the_checklist_api_answers_the_camera_steps(client_of, camera) -> None:
    data = client_of.get(f"/api/cameras/{camera.pk}/checklist").json()
    assert data["camera_name"] == "cam1"
    assert {s["key"]: s["state_label"] for s in data["steps"]}["roi"] == "not needed"


def test_the_plan_is_turned_from_the_site_page_and_the_workbench_shows_it(client_of, site, camera) -> None:
    site.plan_image.save("plan.png", _png(), save=True)
    site.plan_pixel_to_plan = [[0.05, 0.0, 0.0], [0.0, -0.05, 15.0], [0.0, 0.0, 1.0]]
    site.save()
    response = client_of.post(f"/sites/{site.pk}/plan-rotation/", {"rotation_deg": "90", "back": f"/sites/{site.pk}/"})
    assert response.status_code == 302 and response["Location"] == f"/sites/{site.pk}/"
    site.refresh_from_db()
    assert site.plan_rotation_deg == 90.0
    html = client_of.get(f"/sites/{site.pk}/").content.decode()
    assert 'data-plan-rotation="90"' in html
    assert 'class="north-arrow" data-north="90"' in html
    bench = client_of.get(f"/cameras/{camera.pk}/calibrate/").content.decode()
    assert 'id="plan-view" data-plan-rotation="90"' in bench
    client_of.post(f"/sites/{site.pk}/plan-rotation/", {"north_up": "1"})
    site.refresh_from_db()
    assert site.plan_rotation_deg == 0.0


def test_a_rotation_that_is_not_a_number_is_refused_on_the_page(client_of, site) -> None:
    response = client_of.post(f"/sites/{site.pk}/plan-rotation/", {"rotation_deg": "north"}, follow=True)
    assert "Nothing was saved" in response.content.decode()
    site.refresh_from_db()
    assert site.plan_rotation_deg == 0.0


def test_an_outsider_cannot_turn_the_plan(outsider, site) -> None:
    client = Client()
    client.force_login(outsider)
    assert client.post(f"/sites/{site.pk}/plan-rotation/", {"rotation_deg": "90"}).status_code == 404
    assert client.get(f"/api/cameras/{site.cameras.first().pk}/checklist").status_code == 404
    site.refresh_from_db()
    assert site.plan_rotation_deg == 0.0
