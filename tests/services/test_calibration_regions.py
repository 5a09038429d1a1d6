"""Homography regions and the camera pose, against the database: workbench services, the pairs API,
site files (export, import, compatibility), the fit_homography command, and the fusion mapping."""

from __future__ import annotations

import json
from io import StringIO
from pathlib import Path

import numpy as np
import pytest
from django.core.exceptions import ValidationError
from django.core.management import CommandError, call_command

from calibration import workbench_services as cams
from calibration.models import Camera, Site
from calibration.services import site_export, site_import
from core.fusion.mapping import CalibrationError, HomographyMapping, RegionMapping, camera_pose, mappings_from_site
from tests.scene_factory import HEIGHT, PLAN_POINTS, WIDTH, K, project, true_homography

pytestmark = pytest.mark.django_db

LEFT = [[0.0, 0.0], [384.0, 0.0], [384.0, 576.0], [0.0, 576.0]]
RIGHT = [[384.0, 0.0], [768.0, 0.0], [768.0, 576.0], [384.0, 576.0]]
#: Ground points spread over both halves of the frame (the camera looks north from (0, -8)).
GROUND = np.array([[x, y] for x in (-7.0, -4.5, -2.0, 2.0, 4.5, 7.0) for y in (1.0, 6.0, 12.0)])


@pytest.fixture
def camera(site) -> Camera:
    camera = site.cameras.get(name="cam1")
    camera.image_width, camera.image_height = WIDTH, HEIGHT
    camera.save()
    return camera


def _pairs(plan: np.ndarray, image: np.ndarray | None = None) -> list[dict[str, list[float]]]:
    image = project(plan) if image is None else image
    rows = zip(image, plan, strict=True)
    return [{"image": [float(u), float(v)], "plan": [float(x), float(y)]} for (u, v), (x, y) in rows]


def _raised_right(plan: np.ndarray) -> np.ndarray:
    """A scene whose right half is not on the same plane: its plan points are where a surface 0.6 m
    above the ground would put them (scaled towards the camera), so one homography cannot fit both."""
    image = project(plan)
    right = image[:, 0] > 384
    moved = plan.copy()
    centre = np.array([0.0, -8.0])
    moved[right] = centre + (plan[right] - centre) * (1 - 0.6 / 8.0)
    return moved


# --------------------------------------------------------------------------------------------
# Regions in the workbench services
# --------------------------------------------------------------------------------------------


def test_pairs_inside_each_region_get_their_own_exact_fit(camera: Camera) -> None:
    plan = _raised_right(GROUND)
    outcome = cams.camera_pairs_update(
        camera=camera,
        pairs=_pairs(plan, project(GROUND)),
        regions=[{"name": "west", "polygon": LEFT}, {"name": "east", "polygon": RIGHT}],
    )
    camera.refresh_from_db()
    assert [r["name"] for r in camera.regions] == ["west", "east"]
    assert all(r["H"] is not None for r in camera.regions)
    west, east = outcome.regions
    assert west["fitted"]
    assert east["fitted"]
    assert west["rms_m"] < 1e-6
    assert east["rms_m"] < 1e-6
    assert len(west["members"]) == 9
    assert len(east["members"]) == 9
    assert set(outcome.region_of) == {"west", "east"}
    assert max(e for e in outcome.region_errors_m if e is not None) < 1e-6
    assert outcome.rms_m is not None, "one homography cannot fit two planes"
    assert outcome.rms_m > 0.05, "one homography cannot fit two planes"


def test_a_region_with_too_few_pairs_is_kept_but_unfitted_and_says_how_many_to_add(camera: Camera) -> None:
    outcome = cams.camera_pairs_update(
        camera=camera, pairs=_pairs(PLAN_POINTS), regions=[{"name": "corner", "polygon": [[0, 0], [200, 0], [0, 200]]}]
    )
    camera.refresh_from_db()
    (region,) = outcome.regions
    assert not region["fitted"]
    assert "add 4 more" in region["message"]
    assert camera.regions[0]["H"] is None
    assert camera.H is not None
    assert outcome.region_of == [None] * len(PLAN_POINTS)


@pytest.mark.parametrize(
    ("regions", "words"),
    [
        ([{"name": "", "polygon": LEFT}], "name"),
        ([{"name": "a", "polygon": [[0, 0], [10, 0]]}], "at least 3"),
        ([{"name": "a", "polygon": [[0, 0], [900, 0], [900, 100]]}], "outside the 768×576 frame"),
        ([{"name": "a", "polygon": [[0, 0], [10, 10], [20, 20]]}], "no area"),
        ([{"name": "a", "polygon": [[0, 0], [float("nan"), 0], [0, 9]]}], "finite"),
        ([{"name": "a", "polygon": LEFT}, {"name": "a", "polygon": RIGHT}], "Two regions"),
        ("west", "list"),
    ],
)
def test_a_bad_region_is_refused_and_nothing_is_saved(camera: Camera, regions, words: str) -> None:
    cams.camera_pairs_update(camera=camera, pairs=_pairs(PLAN_POINTS), regions=[{"name": "w", "polygon": LEFT}])
    with pytest.raises(ValidationError) as error:
        cams.camera_regions_set(camera=camera, regions=regions)
    assert words.lower() in " ".join(error.value.messages).lower()
    camera.refresh_from_db()
    assert [r["name"] for r in camera.regions] == ["w"]


def test_the_pairs_api_saves_regions_and_refuses_bad_ones_with_a_message(client, owner, camera: Camera) -> None:
    client.force_login(owner)
    url = f"/api/cameras/{camera.pk}/pairs"
    client.post(url, {"pairs": _pairs(GROUND)}, content_type="application/json")
    ok = client.post(url, {"regions": [{"name": "west", "polygon": LEFT}]}, content_type="application/json")
    assert ok.status_code == 200
    assert ok.json()["regions"][0]["fitted"]
    assert len(ok.json()["pairs"]) == len(GROUND), "posting only regions keeps the pairs"
    bad = client.post(
        url, {"regions": [{"name": "x", "polygon": [[0, 0], [5000, 0], [0, 10]]}]}, content_type="application/json"
    )
    assert bad.status_code == 400
    assert "outside" in bad.json()["error"]
    camera.refresh_from_db()
    assert [r["name"] for r in camera.regions] == ["west"]


# --------------------------------------------------------------------------------------------
# The camera pose
# --------------------------------------------------------------------------------------------


def _with_lens(camera: Camera, focal: float = 600.0) -> None:
    cams.camera_intrinsics_from_values(
        camera=camera, K=[[focal, 0, 384], [0, focal, 288], [0, 0, 1]], dist=[0, 0, 0, 0], kind="pinhole"
    )


def test_with_known_intrinsics_the_camera_pose_is_used_and_finds_the_camera(camera: Camera) -> None:
    _with_lens(camera)
    noisy = project(GROUND) + np.random.default_rng(1).normal(0, 1.0, (len(GROUND), 2))
    outcome = cams.camera_pairs_update(camera=camera, pairs=_pairs(GROUND, noisy))
    camera.refresh_from_db()
    assert outcome.model == "pose"
    assert camera.ground_model == "pose"
    assert outcome.pose is not None
    assert outcome.pose["rms_px"] < 1.5
    assert "6 parameters" in outcome.model_reason
    pose = camera_pose(K, camera.H)
    np.testing.assert_allclose(pose.centre, [0.0, -8.0, 8.0], atol=0.15)
    assert outcome.homography_rms_m is not None
    assert outcome.rms_m is not None


def test_with_a_wrong_focal_length_the_homography_is_kept_and_the_reason_given(camera: Camera) -> None:
    _with_lens(camera, focal=900.0)  # the true camera has 600 px
    noisy = project(GROUND) + np.random.default_rng(1).normal(0, 0.5, (len(GROUND), 2))
    outcome = cams.camera_pairs_update(camera=camera, pairs=_pairs(GROUND, noisy))
    camera.refresh_from_db()
    assert outcome.model == "homography"
    assert camera.ground_model == "homography"
    assert "significantly better" in outcome.model_reason


def test_without_intrinsics_there_is_no_pose_and_the_homography_is_used(camera: Camera) -> None:
    outcome = cams.camera_pairs_update(camera=camera, pairs=_pairs(GROUND))
    assert outcome.model == "homography"
    assert outcome.pose is None
    assert "no lens intrinsics" in outcome.model_reason


# --------------------------------------------------------------------------------------------
# Site files
# --------------------------------------------------------------------------------------------


def test_regions_and_the_pose_survive_export_and_import(camera: Camera, south_team) -> None:
    _with_lens(camera)
    noisy = project(GROUND) + np.random.default_rng(2).normal(0, 1.0, (len(GROUND), 2))
    cams.camera_pairs_update(
        camera=camera,
        pairs=_pairs(GROUND, noisy),
        regions=[
            {"name": "west", "polygon": LEFT},
            {"name": "corner", "polygon": [[700, 500], [768, 500], [768, 576]]},
        ],
    )
    exported = site_export(site=camera.site)
    cam1 = next(c for c in exported["cameras"] if c["name"] == "cam1")
    assert cam1["ground_model"] == "pose"
    assert [r["name"] for r in cam1["regions"]] == ["west", "corner"]
    assert cam1["regions"][1]["H"] is None
    copy = site_import(team=south_team, data=json.loads(json.dumps(exported)), name="Copy")
    assert site_export(site=copy) == {**exported, "name": "Copy"}


def test_a_camera_without_regions_exports_exactly_the_keys_of_design_md(camera: Camera) -> None:
    cams.camera_pairs_update(camera=camera, pairs=_pairs(PLAN_POINTS))
    cam1 = next(c for c in site_export(site=camera.site)["cameras"] if c["name"] == "cam1")
    assert set(cam1) == {"name", "image_size", "model", "K", "dist", "point_pairs", "H"}


def test_a_site_file_region_without_H_is_fitted_from_the_pairs_inside(south_team) -> None:
    plan = _raised_right(GROUND)
    data = {
        "name": "R",
        "cameras": [
            {
                "name": "c",
                "image_size": [WIDTH, HEIGHT],
                "point_pairs": _pairs(plan, project(GROUND)),
                "regions": [{"name": "east", "polygon": RIGHT}],
            }
        ],
    }
    camera = site_import(team=south_team, data=data).cameras.get()
    (east,) = camera.regions
    east_pairs = [p for p in camera.point_pairs if p["image"][0] > 384]
    H = np.asarray(east["H"])
    image = np.asarray([p["image"] for p in east_pairs])
    est = np.column_stack([image, np.ones(len(image))]) @ H.T
    np.testing.assert_allclose(est[:, :2] / est[:, 2:], [p["plan"] for p in east_pairs], atol=1e-6)


@pytest.mark.parametrize(
    ("regions", "words"),
    [
        ([{"name": "a", "polygon": [[0, 0], [900, 0], [900, 100]]}], "regions[0]: Region 'a' reaches outside"),
        ([{"name": "a", "polygon": LEFT}, {"name": "a", "polygon": RIGHT}], "regions[1]: the region name 'a'"),
        ([{"polygon": LEFT}], 'regions[0]: needs a "name"'),
        ([{"name": "a", "polygon": LEFT, "H": [[1, 0], [0, 1]]}], "regions[0].H: must be an invertible"),
        ({"name": "a"}, "regions: a list"),
    ],
)
def test_a_bad_region_in_a_site_file_names_its_place_and_nothing_is_imported(south_team, regions, words) -> None:
    before = Site.objects.count()
    data = {"name": "Bad", "cameras": [{"name": "c", "image_size": [WIDTH, HEIGHT], "regions": regions}]}
    with pytest.raises(ValidationError) as error:
        site_import(team=south_team, data=data)
    assert f"cameras[0] (c).{words}" in " ".join(error.value.messages)
    assert Site.objects.count() == before


def test_a_site_file_asking_for_a_pose_without_intrinsics_is_refused(south_team) -> None:
    data = {
        "name": "P",
        "cameras": [
            {"name": "c", "image_size": [WIDTH, HEIGHT], "ground_model": "pose", "H": true_homography().tolist()}
        ],
    }
    with pytest.raises(ValidationError, match=r"ground_model: \"pose\" needs the intrinsics K"):
        site_import(team=south_team, data=data)


# --------------------------------------------------------------------------------------------
# The command line and the fusion mapping
# --------------------------------------------------------------------------------------------


def test_fit_homography_prints_the_pose_and_each_region(tmp_path: Path) -> None:
    plan = _raised_right(GROUND)
    site = {
        "name": "T",
        "cameras": [
            {
                "name": "cam1",
                "image_size": [WIDTH, HEIGHT],
                "K": K.tolist(),
                "dist": [0, 0, 0, 0],
                "point_pairs": _pairs(plan, project(GROUND)),
                "regions": [
                    {"name": "west", "polygon": LEFT},
                    {"name": "east", "polygon": RIGHT},
                    {"name": "tiny", "polygon": [[0, 0], [50, 0], [0, 50]]},
                ],
            }
        ],
    }
    path = tmp_path / "site.json"
    path.write_text(json.dumps(site))
    out = StringIO()
    call_command("fit_homography", "--site", str(path), "--camera", "cam1", stdout=out)
    report = json.loads(out.getvalue())
    west, east, tiny = report["regions"]
    assert west["rms_m"] < 1e-6
    assert east["rms_m"] < 1e-6
    assert len(east["pairs"]) == 9
    assert tiny["H"] is None
    assert "0 pair(s) inside" in tiny["message"]
    assert report["pose"]["rms_px"] > 1.0, "two planes fit neither one pose nor one H"
    assert report["rms_m"] > 0.05, "two planes fit neither one pose nor one H"
    assert report["ground_model"] in ("pose", "homography")
    assert report["ground_model_reason"].startswith("Using the")


def test_fit_homography_names_a_bad_region_and_fails(tmp_path: Path) -> None:
    site = {
        "name": "T",
        "cameras": [
            {
                "name": "cam1",
                "image_size": [WIDTH, HEIGHT],
                "point_pairs": _pairs(GROUND),
                "regions": [{"name": "w", "polygon": [[0, 0], [9000, 0], [0, 10]]}],
            }
        ],
    }
    path = tmp_path / "site.json"
    path.write_text(json.dumps(site))
    with pytest.raises(CommandError, match=r"regions\[0\]: Region 'w' reaches outside"):
        call_command("fit_homography", "--site", str(path), "--camera", "cam1")


def test_the_mapping_uses_each_regions_homography_and_the_whole_image_one_outside(camera: Camera) -> None:
    _with_lens(camera)
    plan = _raised_right(GROUND)
    cams.camera_pairs_update(
        camera=camera, pairs=_pairs(plan, project(GROUND)), regions=[{"name": "east", "polygon": RIGHT}]
    )
    site = site_export(site=camera.site)
    mapping = mappings_from_site({"cameras": [c for c in site["cameras"] if c["name"] == "cam1"]})["cam1"]
    assert isinstance(mapping, RegionMapping)
    east = np.array([[6.0, 9.0]])
    west = np.array([[-6.0, 9.0]])
    raised = _raised_right(np.vstack([east, [[0.0, 0.0]]]))[:1]  # where the east surface maps (6, 9)
    np.testing.assert_allclose(mapping.to_plan(project(east)), raised, atol=1e-6)
    whole = np.asarray(camera.H)
    w = np.array([*project(west)[0], 1.0]) @ whole.T
    np.testing.assert_allclose(mapping.to_plan(project(west)), [w[:2] / w[2]], atol=1e-9)
    plan_xy, jac = mapping.to_plan_with_jacobian(project(np.vstack([east, west])))
    assert np.all(np.isfinite(jac))
    assert np.all(np.isfinite(plan_xy))


def test_a_region_without_a_homography_stops_the_mapping_naming_camera_and_region(camera: Camera) -> None:
    _with_lens(camera)
    tiny = [{"name": "tiny", "polygon": [[0, 0], [9, 0], [0, 9]]}]
    cams.camera_pairs_update(camera=camera, pairs=_pairs(GROUND), regions=tiny)
    site = site_export(site=camera.site)
    with pytest.raises(CalibrationError, match=r"camera 'cam1': region 'tiny' has no homography"):
        mappings_from_site({"cameras": [c for c in site["cameras"] if c["name"] == "cam1"]})


def test_a_pose_camera_maps_points_above_the_ground(camera: Camera) -> None:
    _with_lens(camera)
    cams.camera_pairs_update(camera=camera, pairs=_pairs(GROUND))
    site = site_export(site=camera.site)
    mapping = mappings_from_site({"cameras": [c for c in site["cameras"] if c["name"] == "cam1"]})["cam1"]
    assert isinstance(mapping, HomographyMapping)
    assert mapping.pose is not None
    head = np.array([[2.0, 10.0, 1.7]])
    px = mapping.project_world(head)
    np.testing.assert_allclose(mapping.to_plan_at_height(px, 1.7), head[:, :2], atol=1e-6)
