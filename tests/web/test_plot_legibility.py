"""Plans and heat maps a reader can read (issue 17, item 7): a colour per class, zone names on the plan, the heat
map's cell in the right unit, conflicts marked by type and severity, and axes fitted to the site."""

from __future__ import annotations

import colorsys
import itertools

import numpy as np

from conflicts import plots

# An 80 m square plan (the demo's: 1600 px at 5 cm), north up, its top-left corner at (-40, 40).
PLAN = plots.PlanBackdrop("/plan", 1600, 1600, ((0.05, 0.0, -40.0), (0.0, -0.05, 40.0), (0.0, 0.0, 1.0)))
ZONES = [("Crosswalk N", [[-3.0, 8.0], [3.0, 8.0], [3.0, 11.0], [-3.0, 11.0]])]


def _hue(colour: str) -> float:
    r, g, b = (int(colour[k : k + 2], 16) / 255 for k in (1, 3, 5))
    return colorsys.rgb_to_hsv(r, g, b)[0] * 360


def _heatmap(frame: plots.PlotFrame) -> dict:
    return plots.conflict_heatmap_figure(
        frame=frame,
        x=np.array([0.0, 1.0, 2.0, -4.0]),
        y=np.array([9.0, 9.5, 0.0, -2.0]),
        labels=["a", "b", "c", "d"],
        links=["/1", "/2", "/3", "/4"],
        zones=ZONES,
        types=["pedestrian", "pedestrian", "rear-end", "crossing"],
        severities=["serious", "conflict", "conflict", "serious"],
    )


def test_every_class_has_its_own_colour_far_from_the_others() -> None:
    hues = {name: _hue(colour) for name, colour in plots.CLASS_COLOURS.items()}
    for (a, ha), (b, hb) in itertools.combinations(hues.items(), 2):
        gap = min(abs(ha - hb), 360 - abs(ha - hb))
        assert gap >= 28, f"{a} and {b} are {gap:.0f}° apart"


def test_the_heat_map_names_its_cell_and_marks_conflicts_by_type_and_severity() -> None:
    figure = _heatmap(plots.plot_frame(PLAN))
    heat = next(t for t in figure["data"] if t["type"] == "heatmap")
    assert "2 m × 2 m cell" in heat["colorbar"]["title"]["text"] and "m²" not in heat["colorbar"]["title"]["text"]
    marks = {t["name"]: t for t in figure["data"] if t.get("meta", {}).get("role") == "conflicts"}
    assert sorted(marks) == [
        "crossing · serious",
        "pedestrian · conflict",
        "pedestrian · serious",
        "rear-end · conflict",
    ]
    assert marks["pedestrian · serious"]["marker"]["color"] != marks["pedestrian · conflict"]["marker"]["color"]
    assert marks["pedestrian · serious"]["marker"]["symbol"] == marks["pedestrian · conflict"]["marker"]["symbol"]
    assert (
        len(
            {
                marks[n]["marker"]["symbol"]
                for n in ("crossing · serious", "pedestrian · serious", "rear-end · conflict")
            }
        )
        == 3
    )
    assert marks["pedestrian · conflict"]["customdata"] == ["/2"], "each point still opens its conflict"


def test_zone_names_are_written_on_the_plan() -> None:
    figure = _heatmap(plots.plot_frame(PLAN))
    labels = [t for t in figure["data"] if t.get("meta", {}).get("role") == "zone-label"]
    assert [t["text"] for t in labels] == [["Crosswalk N"]]
    assert (labels[0]["x"][0], labels[0]["y"][0]) == (0.0, 9.5), "at the zone's centre"


def test_the_axes_fit_the_site_not_the_whole_plan() -> None:
    layout = _heatmap(plots.plot_frame(PLAN))["layout"]
    (x0, x1), (y0, y1) = layout["xaxis"]["range"], layout["yaxis"]["range"]
    assert -40 <= x0 < -4 and 3 < x1 <= 40 and x1 - x0 < 40, "around the conflicts and the zone, inside the plan"
    assert -40 <= y0 < -2 and 11 < y1 <= 40 and y1 - y0 < 40
    assert layout["images"][0]["sizex"] == 80.0, "the plan is still placed whole"
