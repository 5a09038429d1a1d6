"""In Chromium: the calibration checklist follows the workbench's changes, its links open the step's tool, and
on a turned plan (north not up) a click still lands on the plan point under the pointer."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tests.browser import workbench_factory as bench
from tests.browser.actions import _open, _until, log_in
from tests.browser.workbench_factory import PLAN_SIZE, _click, _plan_px
from tests.scene_factory import PLAN_POINTS, WIDTH, project

pytestmark = [pytest.mark.browser, pytest.mark.django_db(transaction=True)]

calibration_site = bench.calibration_site  # the workbench tests' camera: a frame, and a plan seen from above


def _step(page, key: str) -> str:
    return page.locator(f"#checklist li[data-step={key}]").get_attribute("data-state")


def test_the_checklist_follows_the_pairs_and_its_links_open_the_tools(page, owner, calibration_site) -> None:
    camera = calibration_site
    log_in(page, owner.username)
    page.goto(f"/cameras/{camera.pk}/calibrate/")
    page.wait_for_function("document.getElementById('camera-frame').naturalWidth > 0")
    page.wait_for_function("document.getElementById('plan-image').naturalWidth > 0")
    assert [_step(page, k) for k in ("lens", "scale", "pairs", "zones", "roi")] == [
        "fine", "done", "todo", "todo", "fine",
    ]  # fmt: skip
    image_pts, plan_pts = project(PLAN_POINTS[:4]), _plan_px(PLAN_POINTS[:4])
    for i, (image_pt, plan_pt) in enumerate(zip(image_pts, plan_pts, strict=True)):
        _click(page, "#camera-frame", image_pt, WIDTH)
        _click(page, "#plan-image", plan_pt, PLAN_SIZE[0])
        page.wait_for_function(f"document.querySelectorAll('#pair-table tr.pair').length === {i + 1}")
    page.wait_for_function("document.querySelector('#checklist li[data-step=pairs]').dataset.state === 'check'")
    assert "Exact fit, no check possible" in page.locator("#checklist li[data-step=pairs]").inner_text()
    assert "exact fit, no check possible" in page.locator("#fit-summary").inner_text()
    # The zones step's link opens the zone tools of the plan.
    page.locator("#checklist li[data-step=zones] a.step-fix").click()
    page.wait_for_function("document.querySelector('input[name=plan-mode][value=zone]').checked")
    assert page.locator("#zone-tools").is_visible()
    # The overlay slider says what it is and how much.
    page.fill("#overlay-opacity", "30")
    assert page.locator("#overlay-opacity-value").inner_text() == "30%"
    assert page.get_by_label("Overlay opacity").count() == 1


def _client_of(page, plan_px: np.ndarray, degrees: float) -> tuple[float, float]:
    """Where the plan pixel ``plan_px`` is on the screen when the plan is turned ``degrees`` clockwise about its
    centre (worked out from the layout, not from the page's own mapping)."""
    box = page.locator("#plan-view").bounding_box()
    width = page.locator("#plan-pane").evaluate("el => el.offsetWidth")
    scale = width / PLAN_SIZE[0]
    x, y = (plan_px[0] - PLAN_SIZE[0] / 2) * scale, (plan_px[1] - PLAN_SIZE[1] / 2) * scale
    t = math.radians(degrees)
    cx, cy = box["x"] + box["width"] / 2, box["y"] + box["height"] / 2
    return cx + x * math.cos(t) - y * math.sin(t), cy + x * math.sin(t) + y * math.cos(t)


def test_on_a_turned_plan_a_click_lands_on_the_plan_point_under_it(page, owner, calibration_site) -> None:
    site = calibration_site.site
    site.plan_rotation_deg = 90.0
    site.save()
    log_in(page, owner.username)
    page.goto(f"/cameras/{calibration_site.pk}/calibrate/")
    page.wait_for_function("document.getElementById('plan-image').naturalWidth > 0")
    page.wait_for_function("document.getElementById('plan-view').style.width !== ''")
    box = page.locator("#plan-view").bounding_box()
    assert box["width"] > box["height"]  # a 400×520 plan turned a quarter is wider than tall
    # North was up in the image: on the page it now points right.
    assert page.locator(".north-arrow svg").evaluate("el => el.style.transform") == "rotate(90deg)"
    target = PLAN_POINTS[4]
    page.mouse.click(*_client_of(page, _plan_px(target[None, :])[0], 90.0))
    clicked = page.evaluate("window.workbench.pending.plan")
    assert np.hypot(*(np.asarray(clicked) - target)) < 0.1, clicked  # 2 plan pixels at 5 cm each


def test_the_site_page_and_a_turned_workbench_run_under_the_policy(strict_page, owner, calibration_site) -> None:
    page = strict_page
    errors: list[str] = []
    page.on("pageerror", lambda error: errors.append(str(error)))
    site = calibration_site.site
    site.plan_rotation_deg = 30.0
    site.save()
    log_in(page, owner.username)
    _open(page, f"/sites/{site.pk}/")
    _until(page, "document.getElementById('site-plan-view').style.width !== ''")
    assert page.locator("#checklist-table tbody tr").count() == site.cameras.count()
    _open(page, f"/cameras/{calibration_site.pk}/calibrate/")
    _until(page, "document.getElementById('plan-view').style.width !== ''")
    assert page.evaluate("window.__violations") == []
    assert errors == []
