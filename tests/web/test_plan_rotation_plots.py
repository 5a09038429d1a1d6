"""The results plots turn the plan as the site shows it (issue 17, item 7: ``Site.plan_rotation_deg``).

The calibration workbench draws a plan turned so that its streets read as the engineer knows them; the
results plots drew it unturned, so the overview and the workbench looked like two different sites. Now the
plotted coordinates and the plan image turn together (the image served turned: Plotly cannot turn a layout
image), a north arrow says where north is, and the hover texts and files keep plan metres.
"""

from __future__ import annotations

import json
import math

import cv2
import numpy as np
import pytest
from django.test import Client

from calibration.plan_image import display_copy
from calibration.plan_view import plan_view
from conflicts import plots
from conflicts import selectors as sel
from conflicts.models import Conflict
from tests.results_factory import CID, build_results

NORTH_UP = ((0.1, 0.0, 0.0), (0.0, -0.1, 30.0), (0.0, 0.0, 1.0))  # 400 × 300 px = 40 × 30 m


def _frame(rotation: float, matrix=NORTH_UP) -> plots.PlotFrame:
    return plots.plot_frame(plots.PlanBackdrop("/p", 400, 300, matrix, rotation_deg=rotation))


def test_a_turned_frame_turns_the_points_clockwise_and_boxes_the_turned_image() -> None:
    frame = _frame(90.0)
    x, y = frame.xy([0.0, 0.0], [0.0, 10.0])
    assert (x[1] - x[0], y[1] - y[0]) == pytest.approx((10.0, 0.0)), "north (up) turned 90° clockwise points right"
    x0, x1, y0, y1 = frame.extent()
    assert (x1 - x0, y1 - y0) == pytest.approx((30.0, 40.0)), "a 40 × 30 m plan stands 30 × 40 m turned"
    layout = frame.layout()
    assert layout["xaxis"]["title"]["text"] == "" and layout["xaxis"]["showticklabels"] is False
    (arrow,) = layout["annotations"]
    assert arrow["text"] == "N" and (arrow["ax"], arrow["ay"]) == pytest.approx((34.0, 0.0))
    image = layout["images"][0]
    assert (image["sizex"], image["sizey"]) == pytest.approx((30.0, 40.0))


def test_an_unturned_north_up_plan_keeps_its_metres_axes_and_no_arrow() -> None:
    layout = _frame(0.0).layout()
    assert layout["xaxis"]["title"]["text"] == "x (m, east)" and "annotations" not in layout


def test_the_plots_north_is_the_workbenchs_north() -> None:
    c, s = math.cos(math.radians(25)), math.sin(math.radians(25))
    tilted = ((0.1 * c, 0.1 * s, 3.0), (0.1 * s, -0.1 * c, 30.0), (0.0, 0.0, 1.0))  # a plan drawn 25° off north

    class Site:  # what plan_view reads
        plan_pixel_to_plan = [list(row) for row in tilted]
        plan_rotation_deg = 40.0

    view = plan_view(Site())  # type: ignore[arg-type]
    assert _frame(40.0, tilted).north_deg() == pytest.approx(view.north_deg, abs=0.1)


def test_the_display_copy_is_turned_clockwise_on_a_canvas_that_fits_it() -> None:
    image = np.zeros((20, 40, 3), np.uint8)
    image[:4, :4] = (0, 0, 255)  # a red top-left corner
    turned = cv2.imdecode(
        np.frombuffer(display_copy(cv2.imencode(".png", image)[1].tobytes(), rotation_deg=90), np.uint8),
        cv2.IMREAD_UNCHANGED,
    )
    assert turned.shape[:2] == (40, 20) and turned.shape[2] == 4
    assert turned[1, 18, 2] > 200 and turned[1, 1, 2] < 50, "top-left turned clockwise lands top-right"
    tilted = cv2.imdecode(
        np.frombuffer(display_copy(cv2.imencode(".png", image)[1].tobytes(), rotation_deg=30), np.uint8),
        cv2.IMREAD_UNCHANGED,
    )
    assert tilted[0, -1, 3] == 0, "the corners a turn uncovers are transparent"


@pytest.mark.django_db
def test_the_results_plots_draw_the_plan_turned_with_a_north_arrow(owner, north_team, study) -> None:
    build_results(study)
    study.site.plan_rotation_deg = 30.0
    study.site.save(update_fields=["plan_rotation_deg"])
    client = Client()
    client.force_login(owner)

    overview = json.loads(client.get(f"/studies/{study.pk}/results/overview.json").content)["figure"]
    image = overview["layout"]["images"][0]
    assert image["source"].endswith("&r=30")
    assert [a["text"] for a in overview["layout"]["annotations"]] == ["N"]
    served = client.get(image["source"])
    copy = cv2.imdecode(np.frombuffer(served.content, np.uint8), cv2.IMREAD_UNCHANGED)
    c, s = math.cos(math.radians(30)), math.sin(math.radians(30))
    assert copy.shape[:2] == (round(300 * c + 400 * s), round(400 * c + 300 * s))
    assert image["sizex"] / image["sizey"] == pytest.approx(copy.shape[1] / copy.shape[0], rel=0.01)
    assert "r30" in served["ETag"]

    conflict = Conflict.objects.get(study=study, conflict_id=CID[1])
    replay = client.get(f"/conflicts/{conflict.pk}/").context["figures"]["replay"]
    assert replay["layout"]["annotations"][0]["text"] == "N"
    backdrop = sel.plan_backdrop(site=study.site)
    point = plots.plot_frame(backdrop).xy([conflict.x], [conflict.y])
    marker = replay["data"][-1]
    assert (marker["x"][0], marker["y"][0]) == pytest.approx((point[0][0], point[1][0]), abs=1e-3)
    assert (marker["x"][0], marker["y"][0]) != pytest.approx((conflict.x, conflict.y), abs=0.5), "turned"
    assert "TTC" in client.get(f"/studies/{study.pk}/results/").content.decode()
