"""In Chromium: pick point pairs on a camera frame and a plan, see their errors and the overlay.

The plan image is the demo frame warped to a top view by a known homography, so pairs clicked
at truly corresponding places fit with small errors, and a dragged point shows a large one.
"""

from __future__ import annotations

import pytest

from tests.browser import workbench_factory
from tests.browser.actions import log_in
from tests.browser.workbench_factory import PLAN_SIZE, _click, _plan_px
from tests.scene_factory import PLAN_POINTS, WIDTH, project

calibration_site = workbench_factory.calibration_site  # the fixture, defined with the helpers

pytestmark = [pytest.mark.browser, pytest.mark.django_db(transaction=True)]


def test_clicked_pairs_show_their_errors_the_fit_and_the_overlay(page, owner, calibration_site) -> None:
    camera = calibration_site
    log_in(page, owner.username)
    page.goto(f"/cameras/{camera.pk}/calibrate/")
    page.wait_for_function("document.getElementById('camera-frame').naturalWidth > 0")
    page.wait_for_function("document.getElementById('plan-image').naturalWidth > 0")
    image_pts, plan_pts = project(PLAN_POINTS[:5]), _plan_px(PLAN_POINTS[:5])
    for i, (image_pt, plan_pt) in enumerate(zip(image_pts, plan_pts, strict=True)):
        _click(page, "#camera-frame", image_pt, WIDTH)
        _click(page, "#plan-image", plan_pt, PLAN_SIZE[0])
        page.wait_for_function(f"document.querySelectorAll('#pair-table tr.pair').length === {i + 1}")
    page.locator("#fit-summary:has-text('Homography fitted from 5 pairs')").wait_for()
    errors = [float(t) for t in page.locator("#pair-table td.pair-error").all_inner_texts()]
    assert len(errors) == 5, errors
    assert max(errors) < 0.3, errors
    camera.refresh_from_db()
    assert camera.H is not None
    assert len(camera.point_pairs) == 5

    # Dragging the first pair's camera point far off makes its error large.
    marker = page.locator("#camera-svg circle").first
    box = marker.bounding_box()
    page.mouse.move(box["x"] + box["width"] / 2, box["y"] + box["height"] / 2)
    page.mouse.down()
    page.mouse.move(box["x"] + 80, box["y"] - 60, steps=5)
    page.mouse.up()
    page.wait_for_function(
        "Math.max(...[...document.querySelectorAll('#pair-table td.pair-error')]"
        ".map(td => Number(td.textContent))) > 0.5"
    )

    # The corrected frame warped onto the plan loads over it, with its opacity slider.
    page.check("#show-overlay")
    page.wait_for_function("document.getElementById('overlay-image').naturalWidth === 400")
    page.fill("#overlay-opacity", "30")
    assert page.locator("#overlay-image").evaluate("img => img.style.opacity") == "0.3"

    # Deleting a pair refits, and the pairs survive a reload.
    page.locator("#pair-table button[data-delete='0']").click()
    page.wait_for_function("document.querySelectorAll('#pair-table tr.pair').length === 4")
    page.reload()
    page.wait_for_function("document.querySelectorAll('#pair-table tr.pair').length === 4")
    assert "Homography fitted from 4 pairs" in page.locator("#fit-summary").inner_text()


def test_a_plan_without_a_scale_says_so_when_clicked(page, owner, calibration_site) -> None:
    site = calibration_site.site
    site.plan_pixel_to_plan = None
    site.plan_scale_note = ""
    site.save()
    log_in(page, owner.username)
    page.goto(f"/cameras/{calibration_site.pk}/calibrate/")
    assert "The plan has no scale yet" in page.locator("#scale-note").inner_text()
    page.wait_for_function("document.getElementById('plan-image').naturalWidth > 0")
    _click(page, "#plan-image", (100, 100), PLAN_SIZE[0])
    page.locator("#fit-summary:has-text('Give the plan image its scale first')").wait_for()


def test_the_scale_is_set_by_two_clicks_and_a_distance(page, owner, calibration_site) -> None:
    site = calibration_site.site
    site.plan_pixel_to_plan = None
    site.save()
    log_in(page, owner.username)
    page.goto(f"/cameras/{calibration_site.pk}/calibrate/")
    page.wait_for_function("document.getElementById('plan-image').naturalWidth > 0")
    page.check("input[name=plan-mode][value=scale]")
    _click(page, "#plan-image", (10, 100), PLAN_SIZE[0])
    _click(page, "#plan-image", (390, 100), PLAN_SIZE[0])
    page.fill("#scale-distance", "19")  # 380 px at 5 cm per pixel
    page.click("#scale-save")
    page.locator("#scale-note:has-text('cm per pixel')").wait_for()
    site.refresh_from_db()
    assert site.plan_pixel_to_plan[0][0] == pytest.approx(0.05, rel=0.02)


#: A homography region around the near half of the view: the first 5 PLAN_POINTS fall inside it,
#: the far ones (y ≈ 70–115 px) outside.
NEAR_REGION = [(40.0, 130.0), (730.0, 130.0), (730.0, 370.0), (40.0, 370.0)]


def test_a_region_drawn_on_the_frame_gets_the_pairs_picked_inside_it_and_its_own_errors(
    page, owner, calibration_site
) -> None:
    camera = calibration_site
    log_in(page, owner.username)
    page.goto(f"/cameras/{camera.pk}/calibrate/")
    page.wait_for_function("document.getElementById('camera-frame').naturalWidth > 0")
    page.wait_for_function("document.getElementById('plan-image').naturalWidth > 0")

    # Too few corners: a clear message, nothing saved.
    page.check("input[name=camera-mode][value=region]")
    page.fill("#region-name", "near")
    _click(page, "#camera-frame", NEAR_REGION[0], WIDTH)
    page.click("#region-finish")
    page.locator("#fit-summary:has-text('needs at least 3 points')").wait_for()

    for corner in NEAR_REGION[1:]:
        _click(page, "#camera-frame", corner, WIDTH)
    page.click("#region-finish")
    page.wait_for_function("document.querySelectorAll('#region-table tr.region').length === 1")
    assert page.locator("#region-table .region-name").inner_text() == "near"
    assert "add 4 more" in page.locator("#region-table .region-note").inner_text()
    assert page.locator("#camera-svg polygon.hregion").count() == 1

    page.check("input[name=camera-mode][value=pairs]")
    points = PLAN_POINTS[:6]  # 5 inside the region, the 6th outside it
    image_pts, plan_pts = project(points), _plan_px(points)
    for i, (image_pt, plan_pt) in enumerate(zip(image_pts, plan_pts, strict=True)):
        _click(page, "#camera-frame", image_pt, WIDTH)
        _click(page, "#plan-image", plan_pt, PLAN_SIZE[0])
        page.wait_for_function(f"document.querySelectorAll('#pair-table tr.pair').length === {i + 1}")
    page.wait_for_function("document.querySelector('#region-table .region-pairs').textContent === '5'")
    rms = float(page.locator("#region-table .region-rms").inner_text())
    assert rms < 0.3
    regions = page.locator("#pair-table td.pair-region").all_inner_texts()
    assert regions == ["near"] * 5 + ["—"]
    region_errors = page.locator("#pair-table td.pair-region-error").all_inner_texts()
    assert all(float(e) < 0.3 for e in region_errors[:5])
    assert region_errors[5] == "—"
    camera.refresh_from_db()
    assert camera.regions[0]["name"] == "near"
    assert camera.regions[0]["H"] is not None

    # The region survives a reload; deleting it leaves the pairs and the whole-image fit.
    page.reload()
    page.wait_for_function("document.querySelectorAll('#region-table tr.region').length === 1")
    page.locator("#region-table button[data-delete-region='0']").click()
    page.wait_for_function("document.querySelectorAll('#region-table tr.region').length === 0")
    assert page.locator("#pair-table td.pair-region").all_inner_texts() == ["—"] * 6
    assert "Homography fitted from 6 pairs" in page.locator("#fit-summary").inner_text()
    camera.refresh_from_db()
    assert camera.regions == []
    assert len(camera.point_pairs) == 6


def _frame_point_at(page, client: tuple[float, float]) -> list[float]:
    """The image coordinate (fractional pixels) of a client position over the camera frame."""
    return page.evaluate(
        """([x, y]) => { const svg = document.getElementById('camera-svg'); const p = svg.createSVGPoint();
             p.x = x; p.y = y; const q = p.matrixTransform(svg.getScreenCTM().inverse()); return [q.x, q.y]; }""",
        list(client),
    )


#: In the page: for a few image pixels around the loupe's centre (off the crosshair), the colour of
#: the frame's pixel and the loupe's colours at four places inside that pixel's 8×8 cell.
LOUPE_SAMPLES_JS = """() => {
  const img = document.getElementById('camera-frame'), loupe = document.getElementById('camera-loupe');
  const { zoom, centre } = window.workbench.loupe;
  const frame = document.createElement('canvas');
  frame.width = img.naturalWidth; frame.height = img.naturalHeight;
  const fctx = frame.getContext('2d');
  fctx.drawImage(img, 0, 0);
  const lctx = loupe.getContext('2d'), dpr = loupe.width / loupe.clientWidth, half = loupe.clientWidth / 2;
  const samples = [];
  for (const [du, dv] of [[-3, -2], [2, -3], [-2, 3], [3, 2], [-5, -4], [4, 5]]) {
    const u = Math.floor(centre[0]) + du, v = Math.floor(centre[1]) + dv;
    const want = Array.from(fctx.getImageData(u, v, 1, 1).data.slice(0, 3));
    const got = [];
    for (const [a, b] of [[0.3, 0.3], [0.7, 0.3], [0.3, 0.7], [0.7, 0.7]]) {
      const x = ((u + a - centre[0]) * zoom + half) * dpr, y = ((v + b - centre[1]) * zoom + half) * dpr;
      got.push(Array.from(lctx.getImageData(Math.floor(x), Math.floor(y), 1, 1).data.slice(0, 3)));
    }
    samples.push({ want, got });
  }
  return samples;
}"""


def _wait_saved(page) -> None:
    """Until the last reply from the server is for the pairs the page holds."""
    page.wait_for_function(
        "JSON.stringify(window.workbench.fit.pairs.map(p => p.image)) === "
        "JSON.stringify(window.workbench.pairs.map(p => p.image))"
    )


def test_the_loupe_sub_pixel_clicks_and_arrow_key_nudges(page, owner, calibration_site) -> None:
    camera = calibration_site
    log_in(page, owner.username)
    page.goto(f"/cameras/{camera.pk}/calibrate/")
    page.wait_for_function("document.getElementById('camera-frame').naturalWidth > 0")
    page.wait_for_function("document.getElementById('plan-image').naturalWidth > 0")
    box = page.locator("#camera-frame").bounding_box()
    scale = box["width"] / WIDTH
    assert page.locator("#camera-loupe").is_hidden()

    # Over the frame the loupe follows the pointer: 8 screen pixels per image pixel, no smoothing,
    # centred on the image point under the pointer, showing that point's neighbourhood.
    client = (box["x"] + 431.37 * scale, box["y"] + 290.61 * scale)  # the edge of the pole: not one colour
    page.mouse.move(*client)
    loupe = page.locator("#camera-loupe")
    loupe.wait_for(state="visible")
    assert loupe.get_attribute("data-zoom") == "8"
    state = page.evaluate("window.workbench.loupe")
    assert state["side"] == "image"
    assert state["zoom"] == 8
    assert state["centre"] == pytest.approx(_frame_point_at(page, client), abs=0.002)
    assert state["centre"] == pytest.approx([431.37, 290.61], abs=1.0 / scale)
    samples = page.evaluate(LOUPE_SAMPLES_JS)
    assert len({tuple(s["want"]) for s in samples}) >= 3, samples  # the neighbourhood has texture
    for sample in samples:
        for got in sample["got"]:  # each image pixel is a uniform 8×8 cell of its own colour
            assert max(abs(a - b) for a, b in zip(got, sample["want"], strict=True)) <= 2, sample
    lbox = loupe.bounding_box()
    assert lbox["width"] == pytest.approx(168, abs=5)
    x, y, w, h = lbox["x"], lbox["y"], lbox["width"], lbox["height"]
    inside = x <= client[0] <= x + w and y <= client[1] <= y + h
    assert not inside  # beside the pointer, not over what is being pointed at
    page.mouse.move(box["x"] + box["width"] + 40, box["y"] - 40)  # off the frame: gone
    loupe.wait_for(state="hidden")

    # Five pairs; each click keeps its fraction of a pixel, and the server stores it as clicked.
    image_pts, plan_pts = project(PLAN_POINTS[:5]), _plan_px(PLAN_POINTS[:5])
    clicked = []
    for i, (image_pt, plan_pt) in enumerate(zip(image_pts, plan_pts, strict=True)):
        at = (box["x"] + (image_pt[0] + 0.37) * scale, box["y"] + (image_pt[1] + 0.61) * scale)
        clicked.append(_frame_point_at(page, at))
        page.mouse.click(*at)
        _click(page, "#plan-image", plan_pt, PLAN_SIZE[0])
        page.wait_for_function(f"document.querySelectorAll('#pair-table tr.pair').length === {i + 1}")
    page.locator("#fit-summary:has-text('Homography fitted from 5 pairs')").wait_for()
    assert page.locator("#plan-loupe").is_visible()
    assert page.locator("#camera-loupe").is_hidden()
    camera.refresh_from_db()
    stored = [p["image"] for p in camera.point_pairs]
    for got, want in zip(stored, clicked, strict=True):
        assert got == pytest.approx(want, abs=0.002)
    assert any(abs(u * 10 - round(u * 10)) > 0.05 for u, _ in stored), stored  # not rounded to 0.1 px
    api = page.evaluate(f"fetch('/api/cameras/{camera.pk}/pairs').then(r => r.json())")
    assert [p["image"] for p in api["pairs"]] == stored
    assert page.locator("#pair-table td.pair-image").first.inner_text() == f"{stored[0][0]:.2f}, {stored[0][1]:.2f}"

    # Clicking a point selects it (it does not move, and no new point is started).
    start = stored[0]
    centre = page.evaluate(
        "document.querySelector('#camera-svg circle.point[data-index=\"0\"]').getBoundingClientRect().toJSON()"
    )
    page.mouse.click(centre["x"] + centre["width"] / 2, centre["y"] + centre["height"] / 2)
    page.wait_for_function("document.activeElement.matches('#camera-svg circle.point.selected[data-index=\"0\"]')")
    page.locator("#plan-loupe").wait_for(state="hidden")  # the plan point it was on lost the focus
    assert page.evaluate("window.workbench.pending") is None
    assert page.evaluate("window.workbench.pairs[0].image") == start
    readout = page.locator("#selected-point")
    assert f"Pair 1: camera point {start[0]:.2f}, {start[1]:.2f} px" in readout.inner_text()
    error_before = page.evaluate("window.workbench.fit.errors_m[0]")

    # Arrow keys: 0.25 px a press, Shift 1 px; stored, refitted, shown with two decimals.
    page.keyboard.press("ArrowRight")
    expected = [start[0] + 0.25, start[1]]
    page.wait_for_function(f"Math.abs(window.workbench.fit.pairs[0].image[0] - {expected[0]}) < 1e-6")
    _wait_saved(page)
    camera.refresh_from_db()
    assert camera.point_pairs[0]["image"] == pytest.approx(expected, abs=1e-6)
    error_after = page.evaluate("window.workbench.fit.errors_m[0]")
    assert error_after != error_before
    assert f"camera point {expected[0]:.2f}, {expected[1]:.2f} px; error {error_after:.3f} m" in readout.inner_text()
    assert page.locator("#pair-table td.pair-image").first.inner_text() == f"{expected[0]:.2f}, {expected[1]:.2f}"
    assert page.evaluate("window.workbench.loupe.centre") == pytest.approx(expected, abs=1e-6)

    page.keyboard.press("Shift+ArrowDown")
    for _ in range(4):  # quicker than the refits: the saves are coalesced, the last one wins
        page.keyboard.press("ArrowLeft")
    expected = [start[0] + 0.25 - 1.0, start[1] + 1.0]
    page.wait_for_function(
        f"Math.abs(window.workbench.fit.pairs[0].image[0] - {expected[0]}) < 1e-6"
        f" && Math.abs(window.workbench.fit.pairs[0].image[1] - {expected[1]}) < 1e-6"
    )
    _wait_saved(page)
    camera.refresh_from_db()
    assert camera.point_pairs[0]["image"] == pytest.approx(expected, abs=1e-6)
    assert [p["image"] for p in camera.point_pairs[1:]] == stored[1:]
    assert page.evaluate("window.workbench.fit.errors_m[0]") != error_after

    # A plan point nudges too (in plan-image pixels, stored in metres); Escape lets go.
    plan_before = camera.point_pairs[1]["plan"]
    page.locator("#plan-svg circle.point[data-index='1']").focus()
    page.keyboard.press("ArrowUp")  # up on the plan: north, +0.25 px × 5 cm
    page.wait_for_function(f"Math.abs(window.workbench.fit.pairs[1].plan[1] - {plan_before[1] + 0.0125}) < 1e-6")
    _wait_saved(page)
    camera.refresh_from_db()
    assert camera.point_pairs[1]["plan"] == pytest.approx([plan_before[0], plan_before[1] + 0.0125], abs=1e-6)
    page.keyboard.press("Escape")
    assert page.evaluate("window.workbench.selected") is None
    assert "No point selected" in readout.inner_text()

    # Delete on a focused point removes its pair.
    page.locator("#camera-svg circle.point[data-index='4']").focus()
    page.keyboard.press("Delete")
    page.wait_for_function("document.querySelectorAll('#pair-table tr.pair').length === 4")
    _wait_saved(page)
    camera.refresh_from_db()
    assert len(camera.point_pairs) == 4
    assert camera.point_pairs[0]["image"] == pytest.approx(expected, abs=1e-6)
    assert [p["image"] for p in camera.point_pairs[1:]] == stored[1:4]
