"""The review and reporting pages through Django's test client, and the pure figure builders.

The browser tests (tests/browser/test_results.py) check that the plots render; here: access,
server-side filtering and paging, review decisions, downloads, and the figures' numbers.
"""

from __future__ import annotations

import base64
import gzip
import io
import json
import re
import sqlite3

import numpy as np
import pandas as pd
import pytest
from django.test import Client

from conflicts import conflict_plots, plots
from conflicts.models import Conflict, ReviewDecision
from core.measures import ALL_COLUMNS
from tests.results_factory import CID, NUMBER, build_results, trajectories_frame

pytestmark = pytest.mark.django_db


@pytest.fixture
def results(study):
    return build_results(study)


def _pk(study, number: int) -> int:
    return Conflict.objects.get(study=study, conflict_id=CID[number]).pk


@pytest.fixture
def results_urls(study, results) -> dict[str, tuple[str, str]]:
    s, c = study.pk, _pk(study, 1)
    return {
        "overview": ("get", f"/studies/{s}/results/"),
        "overview data": ("get", f"/studies/{s}/results/overview.json"),
        "conflict table": ("get", f"/studies/{s}/conflicts/"),
        "conflict page": ("get", f"/conflicts/{c}/"),
        "conflict review": ("post", f"/conflicts/{c}/review/"),
        "road user page": ("get", f"/studies/{s}/tracks/1/"),
        "summary": ("get", f"/studies/{s}/summary/"),
        "report": ("get", f"/studies/{s}/report/"),
        "conflicts csv": ("get", f"/studies/{s}/conflicts.csv"),
        "trajectories csv": ("get", f"/studies/{s}/trajectories.csv"),
        "summary csv": ("get", f"/studies/{s}/summary.csv"),
        "traffic intelligence": ("get", f"/studies/{s}/traffic-intelligence.sqlite"),
    }


# --- Access ------------------------------------------------------------------------------------


@pytest.mark.parametrize("who", ["owner", "teammate"])
def test_every_results_page_and_download_opens_for_the_owner_and_a_teammate(request, who, results_urls) -> None:
    client = Client()
    client.force_login(request.getfixturevalue(who))
    for name, (method, url) in results_urls.items():
        if method == "get":
            assert client.get(url).status_code == 200, name


def test_an_outsider_gets_404_for_every_results_page_download_and_review(results_urls, outsider, south_team) -> None:
    client = Client()
    client.force_login(outsider)
    for name, (method, url) in results_urls.items():
        response = getattr(client, method)(url, {"decision": "confirm"} if method == "post" else None)
        assert response.status_code == 404, f"{name} ({url}) gave {response.status_code}"
    assert not ReviewDecision.objects.exists()


def test_an_anonymous_visitor_is_sent_to_log_in_from_every_results_page(results_urls) -> None:
    client = Client()
    for name, (method, url) in results_urls.items():
        response = getattr(client, method)(url)
        assert response.status_code == 302, name
        assert response["Location"].startswith("/login/"), name


def test_a_road_user_or_conflict_that_does_not_exist_is_a_404(client_of, study, results) -> None:
    assert client_of.get(f"/studies/{study.pk}/tracks/no-such-id/").status_code == 404
    assert client_of.get("/conflicts/999999/").status_code == 404


@pytest.mark.parametrize("page", ["results", "conflicts", "summary", "report"])
def test_a_study_without_results_says_so_and_links_back_to_its_page(client_of, study, page) -> None:
    html = client_of.get(f"/studies/{study.pk}/{page}/").content.decode()
    assert "No results yet" in html
    assert f'href="/studies/{study.pk}/"' in html


def test_no_page_loads_anything_from_another_site(client_of, study, results) -> None:
    for url in (f"/studies/{study.pk}/results/", f"/conflicts/{_pk(study, 1)}/", f"/studies/{study.pk}/report/"):
        html = client_of.get(url).content.decode()
        assert "/vendor/plotly.min.js?v=" in html
        # No resource from another host (a CDN or anything else): every src/href is on this site. (A search for
        # the letters "cdn" failed now and then on the page's random CSRF token.)
        assert re.search(r"""(?:src|href)\s*=\s*["'](?:https?:)?//""", html, flags=re.IGNORECASE) is None
        assert "https://" not in html


def test_plotly_is_served_offline_gzipped_and_cached_for_a_year(client_of) -> None:
    zipped = client_of.get("/vendor/plotly.min.js", HTTP_ACCEPT_ENCODING="gzip, br")
    assert zipped.status_code == 200
    assert zipped["Content-Encoding"] == "gzip"
    assert "max-age=31536000" in zipped["Cache-Control"]
    assert b"plotly.js v" in gzip.decompress(zipped.content)[:200]
    plain = Client().get("/vendor/plotly.min.js")  # public library code: no login needed
    assert plain.status_code == 200
    assert "Content-Encoding" not in plain
    assert len(plain.content) > 1_000_000


# --- Overview ----------------------------------------------------------------------------------


def test_the_overview_counts_road_users_by_class_and_shows_the_heat_map(client_of, study, results) -> None:
    response = client_of.get(f"/studies/{study.pk}/results/")
    counts = {row["road_user_class"]: row["n"] for row in response.context["counts"]}
    assert counts == {"car": 3, "person": 2, "bicycle": 1}
    heat = next(t for t in response.context["heatmap"]["data"] if t["type"] == "heatmap")
    assert np.nansum(plots_decode(heat["z"])) == 3


def test_the_overview_data_is_downsampled_and_drawn_on_the_plan(client_of, study, results) -> None:
    response = client_of.get(f"/studies/{study.pk}/results/overview.json", HTTP_ACCEPT_ENCODING="gzip")
    assert response["Content-Encoding"] == "gzip"
    payload = json.loads(gzip.decompress(response.content))
    assert payload["tracks"] == 6
    assert payload["points"] < len(trajectories_frame()) / 4
    traces = {t["name"]: t for t in payload["figure"]["data"] if t["meta"]["role"] == "paths"}
    assert sorted(traces) == ["bicycle", "car", "person"]
    cars = plots_decode(traces["car"]["customdata"]).reshape(-1, 3)
    assert set(np.unique(cars[~np.isnan(cars[:, 0]), 0])) == {2.0, 3.0, 6.0}  # track ids in the hover
    image = payload["figure"]["layout"]["images"][0]
    assert image["source"].startswith(f"/sites/{study.site.pk}/plan/?v=")  # the versioned display copy
    assert (image["x"], image["y"], image["sizex"], image["sizey"]) == pytest.approx((0, 30, 40, 30))
    assert payload["replay"]["step"] == pytest.approx(0.5)
    assert payload["replay"]["start_s"] == 7.5 * 3600


# --- Conflict table ----------------------------------------------------------------------------


def _numbers(response) -> list[int]:
    return [NUMBER.get(row.conflict.conflict_id, 0) for row in response.context["rows"]]


def test_the_conflict_table_filters_from_the_query_string(client_of, study, results) -> None:
    url = f"/studies/{study.pk}/conflicts/"
    assert _numbers(client_of.get(url)) == [1, 2, 3]
    assert _numbers(client_of.get(url, {"severity": "conflict", "conflict_type": "pedestrian"})) == [3]
    assert _numbers(client_of.get(url, {"period": "off-peak"})) == [2]
    assert _numbers(client_of.get(url, {"zone": "Crosswalk N", "review_status": "unreviewed"})) == [1]
    assert _numbers(client_of.get(url, {"time_from": "16:00", "time_to": "18:00"})) == [3]
    html = client_of.get(url, {"sort": "-ttc"}).content.decode()
    assert html.index("5-6-342050") < html.index("1-2-70")


def test_flags_that_need_a_look_and_overlaps_are_listed_apart_with_their_reasons(client_of, study) -> None:
    build_results(study, other_lists=True)
    url = f"/studies/{study.pk}/conflicts/"
    table = client_of.get(url)
    assert _numbers(table) == [1, 2, 3]  # the conflict table holds the conflicts only
    assert [(v, n) for v, _label, n, _link in table.context["lists"]] == [
        ("conflict", 3),
        ("needs_look", 1),
        ("overlap", 1),
    ]
    needs = client_of.get(url, {"listing": "needs_look"})
    assert [row.conflict.conflict_id for row in needs.context["rows"]] == ["1-2-80"]
    assert "no camera saw the first road user (person 1)" in needs.content.decode()
    overlaps = client_of.get(url, {"listing": "overlap"})
    assert [row.conflict.conflict_id for row in overlaps.context["rows"]] == ["3-4-54090"]
    assert "collision or a tracking error" in overlaps.content.decode()
    assert _numbers(client_of.get(url, {"listing": "nonsense"})) == [1, 2, 3]
    overview = client_of.get(f"/studies/{study.pk}/results/")
    assert overview.context["lists"] == {"conflict": 3, "needs_look": 1, "overlap": 1}
    summary = client_of.get(f"/studies/{study.pk}/summary/")
    assert summary.context["summary"].total == 3  # neither list counts in any rate
    csv = client_of.get(f"/studies/{study.pk}/conflicts.csv", {"listing": "needs_look"})
    assert "needs_look.csv" in csv["Content-Disposition"]
    listed = pd.read_csv(io.StringIO(csv.content.decode()))
    assert list(listed["conflict_id"]) == ["C1-2-80"]  # downloads write C<id> (core.spreadsheet.text_id)
    assert listed.columns.get_loc("reason") == len(ALL_COLUMNS)
    everything = pd.read_csv(io.StringIO(client_of.get(f"/studies/{study.pk}/conflicts.csv").content.decode()))
    assert "reason" not in everything.columns
    assert len(everything) == 3


def test_a_bad_filter_value_is_reported_and_ignored(client_of, study, results) -> None:
    response = client_of.get(f"/studies/{study.pk}/conflicts/", {"severity": "dreadful", "zone": "Crosswalk S"})
    assert _numbers(response) == [3]
    assert "Select a valid choice" in response.content.decode()


def test_the_conflict_table_pages_on_the_server_and_keeps_the_filters_in_its_links(client_of, study) -> None:
    build_results(study, extra_conflicts=120)
    url = f"/studies/{study.pk}/conflicts/"
    first = client_of.get(url, {"conflict_type": "pedestrian", "sort": "ttc"})
    assert first.context["page"].paginator.count == 122
    assert len(first.context["rows"]) == 50
    next_link = first.context["page_links"]["next"]
    assert "conflict_type=pedestrian" in next_link
    assert "sort=ttc" in next_link
    assert "page=2" in next_link
    last = client_of.get(url + first.context["page_links"]["last"])
    assert len(last.context["rows"]) == 22
    ttcs = [row.conflict.ttc for row in first.context["rows"]]
    assert ttcs == sorted(ttcs)
    assert len(client_of.get(url, {"per_page": 200}).context["rows"]) == 123


def test_the_table_header_sorts_and_a_second_click_reverses(client_of, study, results) -> None:
    response = client_of.get(f"/studies/{study.pk}/conflicts/", {"sort": "ttc", "severity": "conflict"})
    links = {key: link for key, _label, link, _arrow in response.context["headers"]}
    assert "sort=-ttc" in links["ttc"]
    assert "severity=conflict" in links["ttc"]
    assert "sort=pet" in links["pet"]


# --- Conflict page and reviews ------------------------------------------------------------------


def test_a_review_decision_is_stored_with_who_and_shown_in_the_history(client_of, study, results, owner) -> None:
    pk = _pk(study, 1)
    response = client_of.post(
        f"/conflicts/{pk}/review/", {"decision": "retype", "new_type": "crossing", "note": "the driver turns right"}
    )
    assert response.status_code == 302
    assert response["Location"] == f"/conflicts/{pk}/"
    client_of.post(f"/conflicts/{pk}/review/", {"decision": "confirm"})
    conflict = Conflict.objects.get(pk=pk)
    assert (conflict.conflict_type, conflict.review_status) == ("crossing", "confirmed")
    assert ReviewDecision.objects.filter(conflict=conflict, decided_by=owner).count() == 2
    html = client_of.get(f"/conflicts/{pk}/").content.decode()
    assert "vehicle–pedestrian → crossing" in html  # types in words (issue 17)
    assert "the driver turns right" in html
    assert owner.username in html


def test_confirming_with_then_next_opens_the_next_unreviewed_conflict(client_of, study, results) -> None:
    client_of.post(f"/conflicts/{_pk(study, 2)}/review/", {"decision": "reject"})
    response = client_of.post(f"/conflicts/{_pk(study, 1)}/review/", {"decision": "confirm", "then": "next"})
    assert response["Location"] == f"/conflicts/{_pk(study, 3)}/"


def test_an_incomplete_review_is_refused_with_a_message(client_of, study, results) -> None:
    response = client_of.post(f"/conflicts/{_pk(study, 1)}/review/", {"decision": "note", "note": "  "}, follow=True)
    assert "Write the note first" in response.content.decode()
    assert not ReviewDecision.objects.exists()


def test_the_conflict_page_plots_the_stored_curve_the_replay_and_the_clip_times(client_of, study, results) -> None:
    response = client_of.get(f"/conflicts/{_pk(study, 1)}/")
    figures = response.context["figures"]
    ttc = figures["ttc"]["data"]
    assert ttc[0]["x"][0] == pytest.approx(-3.0)
    assert ttc[0]["y"][0] is None
    assert ttc[1]["y"] == [0.8]
    assert figures["speed_source"] == "the TTC curves file"
    replay = figures["replay"]
    assert len(replay["frames"]) == 61
    assert replay["layout"]["sliders"][0]["active"] == 30
    car_outline = replay["frames"][30]["data"][1]
    assert max(car_outline["x"]) - min(car_outline["x"]) == pytest.approx(4.5)  # a 4.5 m car heading east
    html = response.content.decode()
    assert "Video evidence" in html
    assert "cam1" in html
    assert "cam2" in html


def test_without_a_curve_the_speeds_come_from_the_trajectories_file(client_of, study, results) -> None:
    figures = client_of.get(f"/conflicts/{_pk(study, 2)}/").context["figures"]
    assert figures["speed_source"] == "the trajectories file"
    speeds = figures["speeds"]["data"]
    assert [s["name"] for s in speeds] == ["car 3", "bicycle 4"]
    assert speeds[0]["y"][0] == pytest.approx(3.0)
    assert speeds[1]["y"][0] == pytest.approx(2.5)
    assert len(figures["ttc"]["data"]) == 1, "only the minimum, marked"


def test_a_flag_that_needs_a_look_says_why_on_its_page_and_steps_within_its_list(client_of, study) -> None:
    build_results(study, other_lists=True)
    flag = Conflict.objects.get(study=study, conflict_id="1-2-80")
    html = client_of.get(f"/conflicts/{flag.pk}/").content.decode()
    assert "Flag that needs a look" in html
    assert "Not in the conflict table" in html
    assert "no camera saw the first road user (person 1)" in html
    neighbours = client_of.get(f"/conflicts/{flag.pk}/").context["neighbours"]
    assert neighbours["previous"] is None  # the conflict at 7 s is on another list
    assert neighbours["next"] is None


def test_the_conflict_page_survives_a_missing_trajectories_file(client_of, study, results) -> None:
    results.trajectories.delete()
    response = client_of.get(f"/conflicts/{_pk(study, 2)}/")
    assert response.status_code == 200
    assert response.context["figures"]["replay"] is None


# --- Road user, summary, downloads ---------------------------------------------------------------


def test_the_road_user_page_shows_its_profiles_and_which_cameras_saw_it_when(client_of, study, results) -> None:
    response = client_of.get(f"/studies/{study.pk}/tracks/1/")
    figures = response.context["figures"]
    assert set(figures) == {"path", "profiles", "cameras"}
    rows = {t["name"]: t for t in figures["cameras"]["data"]}
    assert sorted(rows) == ["cam1", "cam2", "no camera (gap bridged)"]
    gap = [
        x
        for x, y in zip(rows["no camera (gap bridged)"]["x"], rows["no camera (gap bridged)"]["y"], strict=True)
        if y is not None
    ]
    assert min(gap) == pytest.approx(5.0)
    assert max(gap) == pytest.approx(5.9)
    assert [c.conflict_id for c in response.context["conflicts"]] == [CID[1]]


def test_the_summary_page_has_both_tables_and_the_box_plot(client_of, study, results) -> None:
    response = client_of.get(f"/studies/{study.pk}/summary/", {"scope": "all"})
    html = response.content.decode()
    assert "morning peak 07:00–09:00" in html
    assert "evening peak 16:30–18:30" in html
    boxes = {b["name"]: b["y"] for b in response.context["boxplot"]["data"]}
    assert boxes == {"crossing": [1.3], "vehicle–pedestrian": [0.8, 1.4]}  # the types in words (issue 17)


def test_the_conflicts_download_keeps_the_tables_filters_or_only_confirmed_ones(client_of, study, results) -> None:
    client_of.post(f"/conflicts/{_pk(study, 3)}/review/", {"decision": "confirm"})
    url = f"/studies/{study.pk}/conflicts.csv"
    everything = pd.read_csv(io.StringIO(client_of.get(url).content.decode()))
    assert len(everything) == 3
    assert list(everything.columns[:3]) == ["t_min_ttc", "x", "y"]
    confirmed = client_of.get(url, {"scope": "confirmed"})
    assert "confirmed-conflicts.csv" in confirmed["Content-Disposition"]
    assert list(pd.read_csv(io.StringIO(confirmed.content.decode()))["conflict_id"]) == ["C" + CID[3]]  # text_id
    filtered = pd.read_csv(io.StringIO(client_of.get(url, {"severity": "serious"}).content.decode()))
    assert list(filtered["conflict_id"]) == ["C" + CID[1]]


def test_the_trajectories_and_traffic_intelligence_downloads_parse(client_of, study, results, tmp_path) -> None:
    response = client_of.get(f"/studies/{study.pk}/trajectories.csv")
    frame = pd.read_csv(io.BytesIO(b"".join(response.streaming_content)))
    assert len(frame) == len(trajectories_frame())
    sqlite_file = tmp_path / "export.sqlite"
    sqlite_file.write_bytes(
        b"".join(client_of.get(f"/studies/{study.pk}/traffic-intelligence.sqlite").streaming_content)
    )
    db = sqlite3.connect(sqlite_file)
    assert db.execute("SELECT COUNT(*) FROM interactions").fetchone()[0] == 3


def test_the_report_lists_the_selected_conflicts_for_printing(client_of, study, results) -> None:
    client_of.post(f"/conflicts/{_pk(study, 2)}/review/", {"decision": "reject"})
    response = client_of.get(f"/studies/{study.pk}/report/", {"scope": "not_rejected"})  # the default: confirmed
    assert [row.conflict.conflict_id for row in response.context["rows"]] == [CID[1], CID[3]]
    assert "Print / save as PDF" in response.content.decode()


# --- Pure figure builders ----------------------------------------------------------------------


def plots_decode(spec: dict[str, str]) -> np.ndarray:
    dtype = {"f4": "<f4", "f8": "<f8", "i4": "<i4"}[spec["dtype"]]
    array = np.frombuffer(base64.b64decode(spec["bdata"]), dtype=dtype)
    return array.reshape([int(n) for n in spec["shape"].split(",")]) if "shape" in spec else array


@pytest.mark.parametrize(
    ("tracks", "hz", "max_points", "expected"),
    [
        ([], 2.0, 100, 0),
        ([101], 2.0, 1000, 21),  # 10 s at 10 Hz → one per half second, both ends
        ([101, 101], 1.0, 1000, 22),
        ([101] * 30, 2.0, 300, 300),  # 630 at 2 Hz: the bins widen until 300 fit
        ([3] * 200, 2.0, 100, 100),  # more tracks than points: an even sample
    ],
)
def test_downsampling_keeps_the_rate_and_the_total_within_limits(tracks, hz, max_points, expected) -> None:
    track = np.concatenate([np.full(n, k) for k, n in enumerate(tracks)]).astype(np.int64) if tracks else np.zeros(0)
    t = np.concatenate([np.arange(n) / 10.0 for n in tracks]) if tracks else np.zeros(0)
    rows = plots.downsample_tracks(track.astype(np.int64), t, max_hz=hz, max_points=max_points)
    assert len(rows) <= max_points
    assert len(rows) == expected if expected < max_points else True
    if len(tracks) and max_points > 1000:
        assert len(rows) == expected


def test_a_vehicle_footprint_is_a_rectangle_along_its_heading_and_a_pedestrian_a_disc() -> None:
    car = conflict_plots.footprint(10.0, 5.0, 90.0, 4.0, 2.0, disc=False)
    assert car[:, 0].max() - car[:, 0].min() == pytest.approx(2.0)  # heading north: width across x
    assert car[:, 1].max() - car[:, 1].min() == pytest.approx(4.0)
    assert car[0].tolist() == pytest.approx(car[-1].tolist()), "closed"
    person = conflict_plots.footprint(0.0, 0.0, 0.0, 0.6, 0.6, disc=True)
    assert np.hypot(person[:, 0], person[:, 1]) == pytest.approx(np.full(len(person), 0.3))


def test_a_north_up_plan_is_drawn_in_metres_and_a_rotated_one_in_its_pixels() -> None:
    north_up = plots.plot_frame(plots.PlanBackdrop("/p", 400, 300, ((0.1, 0, 0), (0, -0.1, 30), (0, 0, 1))))
    assert not north_up.in_pixels
    assert north_up.extent() == pytest.approx((0, 40, 0, 30))
    angle = np.radians(30)
    c, s = 0.1 * np.cos(angle), 0.1 * np.sin(angle)
    rotated = plots.plot_frame(plots.PlanBackdrop("/p", 400, 300, ((c, s, 5.0), (s, -c, 7.0), (0, 0, 1))))
    assert rotated.in_pixels
    assert rotated.units_per_metre == pytest.approx(10.0)
    u, v = 120.0, 80.0
    x, y = c * u + s * v + 5.0, s * u - c * v + 7.0  # the pixel's plan position
    px, py = rotated.xy(np.array([x]), np.array([y]))
    assert (px[0], py[0]) == pytest.approx((u, -v)), "back to the pixel, y up"
    assert plots.plot_frame(None).backdrop is None


def test_the_heat_map_counts_every_conflict_once_and_leaves_empty_cells_transparent() -> None:
    frame = plots.plot_frame(None)
    figure = plots.conflict_heatmap_figure(
        frame=frame,
        x=np.array([1.0, 1.5, 9.0]),
        y=np.array([1.0, 1.2, 9.0]),
        labels=["a", "b", "c"],
        links=["/1", "/2", "/3"],
    )
    z = plots_decode(next(t for t in figure["data"] if t["type"] == "heatmap")["z"])
    assert np.nansum(z) == 3
    assert np.nanmax(z) == 2
    assert np.isnan(z).sum() == z.size - 2
    assert plots.conflict_heatmap_figure(frame=frame, x=np.zeros(0), y=np.zeros(0), labels=[], links=[])["data"]


def test_typed_arrays_round_trip_and_json_lists_have_no_nan() -> None:
    values = np.array([[1.5, np.nan], [3.0, 4.0]])
    assert np.array_equal(plots_decode(plots.typed(values)), values.astype(np.float32), equal_nan=True)
    assert plots.plain([1.23456, np.nan, np.inf]) == [1.2346, None, None]
