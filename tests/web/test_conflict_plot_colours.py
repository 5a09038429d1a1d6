"""The conflict page's plots in the classes' colours (issue 17, item 7's loose end).

The replay and the speed plot drew the first road user blue and the second red whatever they were, so a
pedestrian was blue there and red on the overview; now both use the one palette (conflicts.plots.CLASS_COLOURS,
the overview's and the class swatches'), and the first is solid, the second dashed, so two cars stay apart.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest
from django.test import Client

from conflicts import conflict_plots, plots
from conflicts.models import Conflict
from tests.results_factory import CID, build_results

REPO = Path(__file__).resolve().parents[2]


@pytest.mark.django_db
def test_the_conflict_pages_plots_colour_each_road_user_by_its_class(owner, north_team, study) -> None:
    build_results(study)
    client = Client()
    client.force_login(owner)
    conflict = Conflict.objects.get(study=study, conflict_id=CID[1])  # person 1 (first), car 2 (second)
    figures = client.get(f"/conflicts/{conflict.pk}/").context["figures"]
    paths = figures["replay"]["data"][:2]
    outlines = figures["replay"]["data"][2:4]
    red, blue = plots.CLASS_COLOURS["person"], plots.CLASS_COLOURS["car"]
    assert [(p["name"], p["line"]["color"], p["line"]["dash"]) for p in paths] == [
        ("person 1", red, "solid"),
        ("car 2", blue, "dash"),
    ]
    assert [o["line"]["dash"] for o in outlines] == ["solid", "dash"]
    assert [s["line"]["color"] for s in figures["speeds"]["data"]] == [red, blue]
    for figure in (figures["replay"], figures["speeds"]):
        assert "solid: first" in figure["layout"]["legend"]["title"]["text"]


def test_two_road_users_of_one_class_differ_by_their_dash() -> None:
    t = np.arange(0.0, 2.0, 0.1)
    speeds = conflict_plots.speed_profiles_figure(series=[("car 1", "car", t, t), ("car 2", "car", t, t)], t_min=1.0)
    lines = [s["line"] for s in speeds["data"]]
    assert lines[0]["color"] == lines[1]["color"] and lines[0]["dash"] != lines[1]["dash"]


def test_the_class_swatches_use_the_plots_palette() -> None:
    css = (REPO / "static/css/results.css").read_text()
    swatches = dict(re.findall(r"\.cls-(\w+) \{ background: (#[0-9a-f]{6}); \}", css))
    assert swatches == plots.CLASS_COLOURS
