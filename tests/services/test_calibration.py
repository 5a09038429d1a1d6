"""Calibrating a site against the database: plan scale, pairs, intrinsics, zones, site files."""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np
import pytest
from django.core.exceptions import ValidationError
from django.core.files.uploadedfile import SimpleUploadedFile

from calibration import workbench_services as cams
from calibration.models import Camera, Site, Zone
from calibration.services import site_export, site_import, site_plan_scale_set, zone_save
from jobs.runner import run_job
from tests.conftest import OPENCV_DATA
from tests.image_factory import _png
from tests.scene_factory import HEIGHT, PLAN_POINTS, WIDTH, project, true_homography
from video_ingest.services import clip_validate
from video_ingest.uploads import clip_create_from_file

pytestmark = pytest.mark.django_db


@pytest.fixture
def camera(site) -> Camera:
    camera = site.cameras.get(name="cam1")
    camera.image_width, camera.image_height = WIDTH, HEIGHT
    camera.save()
    return camera


def _pairs(plan: np.ndarray = PLAN_POINTS, noise_px: float = 0.0) -> list[dict[str, list[float]]]:
    image = project(plan) + np.random.default_rng(3).normal(0, noise_px, (len(plan), 2))
    return [{"image": list(map(float, i)), "plan": list(map(float, p))} for i, p in zip(image, plan, strict=True)]


def test_pairs_from_a_known_camera_fit_its_true_homography_with_no_error(camera: Camera) -> None:
    outcome = cams.camera_pairs_update(camera=camera, pairs=_pairs())
    camera.refresh_from_db()
    assert outcome.rms_m == pytest.approx(0.0, abs=1e-6)
    assert outcome.message == ""
    assert all(e < 1e-6 for e in outcome.errors_m if e is not None)
    H = np.asarray(camera.H)
    np.testing.assert_allclose(H / H[2, 2], true_homography(), atol=1e-6)


def test_one_pixel_of_click_noise_keeps_plan_errors_small(camera: Camera) -> None:
    outcome = cams.camera_pairs_update(camera=camera, pairs=_pairs(noise_px=1.0))
    assert outcome.rms_m is not None
    assert outcome.rms_m < 0.1


def test_fewer_than_four_pairs_are_kept_but_give_no_homography(camera: Camera) -> None:
    outcome = cams.camera_pairs_update(camera=camera, pairs=_pairs()[:3])
    camera.refresh_from_db()
    assert camera.H is None
    assert len(camera.point_pairs) == 3
    assert "add 1 more" in outcome.message


def test_collinear_pairs_give_a_clear_message_and_no_homography(camera: Camera) -> None:
    line = np.array([[-6.0, 2.0], [-2.0, 2.0], [2.0, 2.0], [6.0, 2.0]])
    outcome = cams.camera_pairs_update(camera=camera, pairs=_pairs(line))
    camera.refresh_from_db()
    assert camera.H is None
    assert "collinear" in outcome.message.lower()


def test_a_pair_outside_the_frame_is_refused_and_nothing_is_saved(camera: Camera) -> None:
    cams.camera_pairs_update(camera=camera, pairs=_pairs())
    bad = [*_pairs(), {"image": [900.0, 100.0], "plan": [1.0, 1.0]}]
    with pytest.raises(ValidationError, match="outside the camera's 768×576 frame"):
        cams.camera_pairs_update(camera=camera, pairs=bad)
    camera.refresh_from_db()
    assert len(camera.point_pairs) == len(PLAN_POINTS)


def test_lens_intrinsics_refit_the_homography_on_undistorted_pixels(camera: Camera) -> None:
    dist = np.array([-0.25, 0.08, 0.0, 0.0, 0.0])
    plan = PLAN_POINTS
    image = project(plan, dist=dist)
    pairs = [{"image": list(map(float, i)), "plan": list(map(float, p))} for i, p in zip(image, plan, strict=True)]
    without_lens = cams.camera_pairs_update(camera=camera, pairs=pairs)
    cams.camera_intrinsics_from_values(
        camera=camera, K=[[600, 0, 384], [0, 600, 288], [0, 0, 1]], dist=dist.tolist(), kind="pinhole"
    )
    with_lens = cams.camera_pairs_state(camera=camera)
    assert without_lens.rms_m is not None
    assert without_lens.rms_m > 0.05
    assert with_lens.rms_m is not None
    assert with_lens.rms_m < 1e-4


@pytest.mark.parametrize(
    ("K", "dist", "words"),
    [
        ([[600, 0, 384], [0, 600, 288], [0, 0, 1]], [float("nan"), 0, 0, 0], "NaN"),
        ([[600, 0, 384], [0, 600, 288], [0, 0, 1]], [0.1, 0.2], "coefficients"),
        ([[-600, 0, 384], [0, 600, 288], [0, 0, 1]], [0, 0, 0, 0], "focal"),
    ],
)
def test_bad_intrinsics_are_refused_and_nothing_saved(camera: Camera, K: list, dist: list, words: str) -> None:
    with pytest.raises(ValidationError) as error:
        cams.camera_intrinsics_from_values(camera=camera, K=K, dist=dist, kind="pinhole")
    assert words.lower() in " ".join(error.value.messages).lower()
    camera.refresh_from_db()
    assert camera.K is None


def test_the_published_chessboard_photos_give_the_published_intrinsics(site) -> None:
    photos = sorted(OPENCV_DATA.glob("left[0-9][0-9].jpg"))
    if not photos:
        pytest.skip("Debian package opencv-doc is not installed")
    camera = site.cameras.get(name="cam2")
    uploads = [SimpleUploadedFile(p.name, p.read_bytes()) for p in photos]
    report = cams.camera_intrinsics_from_checkerboard(
        camera=camera, images=uploads, board=(9, 6), square_m=0.025, fisheye=False
    )
    camera.refresh_from_db()
    published = cv2.FileStorage(str(OPENCV_DATA / "left_intrinsics.yml"), cv2.FILE_STORAGE_READ)
    K_published = published.getNode("camera_matrix").mat()
    K = np.asarray(camera.K)
    for row, col in [(0, 0), (1, 1), (0, 2), (1, 2)]:
        assert K[row, col] == pytest.approx(K_published[row, col], rel=0.01)
    assert (camera.image_width, camera.image_height) == (640, 480)
    assert report.rms_px < 0.5
    assert "checkerboard 9×6" in camera.intrinsics_source


def test_a_checkerboard_not_found_in_any_photo_is_a_clear_error(site) -> None:
    camera = site.cameras.get(name="cam2")
    blank = _png(640, 480)
    with pytest.raises(ValidationError, match=r"(?i)checkerboard|corners"):
        cams.camera_intrinsics_from_checkerboard(
            camera=camera, images=[blank], board=(9, 6), square_m=0.025, fisheye=False
        )
    camera.refresh_from_db()
    assert camera.K is None


def test_the_published_intrinsics_file_imports(site) -> None:
    path = OPENCV_DATA / "left_intrinsics.yml"
    if not path.exists():
        pytest.skip("Debian package opencv-doc is not installed")
    camera = site.cameras.get(name="cam3")
    cams.camera_intrinsics_from_file(camera=camera, upload=SimpleUploadedFile(path.name, path.read_bytes()))
    camera.refresh_from_db()
    storage = cv2.FileStorage(str(path), cv2.FILE_STORAGE_READ)
    published = storage.getNode("camera_matrix").mat()
    np.testing.assert_allclose(np.asarray(camera.K), published)
    assert camera.intrinsics_source == "imported from left_intrinsics.yml"


def test_a_plan_without_an_image_cannot_get_a_scale(site) -> None:
    with pytest.raises(ValidationError, match="Upload the plan image"):
        site_plan_scale_set(site=site, p1_px=[0, 0], p2_px=[100, 0], distance_m=5.0)


def test_a_plan_scale_from_two_points_is_saved_with_a_note(site) -> None:
    site.plan_image.save("plan.png", _png(), save=True)
    site = site_plan_scale_set(site=site, p1_px=[0, 0], p2_px=[200, 0], distance_m=10.0)
    assert site.plan_pixel_to_plan == [[0.05, 0.0, 0.0], [0.0, -0.05, 15.0], [0.0, 0.0, 1.0]]
    assert "5.00 cm per pixel" in site.plan_scale_note


def test_zones_need_a_name_a_known_kind_and_three_points(site) -> None:
    zone_save(site=site, name="Crosswalk N", kind="crosswalk", polygon=[[0, 0], [4, 0], [4, 3]])
    for name, kind, polygon, words in [
        ("", "crosswalk", [[0, 0], [1, 0], [1, 1]], "name"),
        ("X", "parking", [[0, 0], [1, 0], [1, 1]], "kind"),
        ("X", "roadway", [[0, 0], [1, 0]], "at least 3"),
        ("Crosswalk N", "crosswalk", [[0, 0], [1, 0], [1, 1]], "already has"),
    ]:
        with pytest.raises(ValidationError, match=words):
            zone_save(site=site, name=name, kind=kind, polygon=polygon)
    assert Zone.objects.filter(site=site).count() == 1


def test_zones_are_drawn_back_onto_the_camera_frame(camera: Camera) -> None:
    cams.camera_pairs_update(camera=camera, pairs=_pairs())
    zone_save(site=camera.site, name="Crosswalk", kind="crosswalk", polygon=[[-4, 4], [4, 4], [4, 7], [-4, 7]])
    (outline,) = cams.zones_in_camera(camera=camera)
    points = np.array([p for p in outline["points"] if p is not None])
    expected = project(np.array([[-4.0, 4.0]]))[0]
    np.testing.assert_allclose(points[0], expected, atol=1e-3)
    assert len(points) > 4, "edges are densified so that lens distortion bends them"


def test_a_site_file_exports_and_imports_to_the_same_calibration(site, camera: Camera, south_team, outsider) -> None:
    site.plan_image.save("plan.png", _png(), save=True)
    site_plan_scale_set(site=site, p1_px=[0, 0], p2_px=[200, 0], distance_m=10.0)
    cams.camera_pairs_update(camera=camera, pairs=_pairs())
    cams.camera_rois_set(camera=camera, rois=[[[0, 300], [768, 300], [768, 576], [0, 576]]])
    zone_save(site=site, name="EB", kind="approach", polygon=[[-20, 0], [-5, 0], [-5, 3], [-20, 3]])
    exported = site_export(site=site)
    text = json.dumps(exported)  # it is plain JSON
    imported = site_import(team=south_team, data=json.loads(text), plan_image=_png(), created_by=outsider, name="Copy")
    again = site_export(site=imported)
    assert again == {**exported, "name": "Copy"}
    cam1 = next(c for c in again["cameras"] if c["name"] == "cam1")
    assert cam1["roi"] == [[0, 300], [768, 300], [768, 576], [0, 576]]


def test_a_site_file_without_H_gets_it_fitted_from_its_pairs(south_team) -> None:
    data = {"name": "Fitted", "cameras": [{"name": "c", "image_size": [WIDTH, HEIGHT], "point_pairs": _pairs()}]}
    site = site_import(team=south_team, data=data)
    H = np.asarray(site.cameras.get().H)
    np.testing.assert_allclose(H / H[2, 2], true_homography(), atol=1e-6)


@pytest.mark.parametrize(
    ("camera_entry", "words"),
    [
        (
            {
                "name": "c",
                "image_size": [WIDTH, HEIGHT],
                "K": [[600, 0, 384], [0, 600, 288], [0, 0, 1]],
                "dist": [float("nan"), 0, 0, 0],
            },
            "NaN",
        ),
        (
            {
                "name": "c",
                "image_size": [WIDTH, HEIGHT],
                "point_pairs": [
                    {"image": [10, 10], "plan": [0, 0]},
                    {"image": [20, 20], "plan": [1, 1]},
                    {"image": [30, 30], "plan": [2, 2]},
                    {"image": [40, 40], "plan": [3, 3]},
                ],
            },
            "collinear",
        ),
        (
            {"name": "c", "image_size": [WIDTH, HEIGHT], "point_pairs": [{"image": [5000, 10], "plan": [0, 0]}]},
            "outside the 768×576 frame",
        ),
        ({"name": "c", "model": "spherical"}, "not one of"),
        ({"name": "c", "H": [[1, 0], [0, 1]]}, "invertible 3×3"),
    ],
)
def test_a_bad_site_file_names_the_problem_and_creates_nothing(south_team, camera_entry: dict, words: str) -> None:
    sites_before = Site.objects.count()
    with pytest.raises(ValidationError) as error:
        site_import(team=south_team, data={"name": "Bad", "cameras": [camera_entry]})
    message = " ".join(error.value.messages)
    assert "cameras[0] (c)" in message
    assert words.lower() in message.lower()
    assert Site.objects.count() == sites_before
    assert not Camera.objects.filter(name="c").exists()


def test_the_overlay_warps_the_corrected_frame_onto_the_plan(camera: Camera, study, demo_clip: Path) -> None:
    _clip, job = clip_create_from_file(
        study=study,
        camera=camera,
        source=demo_clip,
        original_name="cam1.avi",
        start_offset_s=0.0,
        user=None,
        move=False,
        enqueue=False,
    )
    run_job(job_id=job.pk, service=clip_validate)
    site = camera.site
    site.plan_image.save("plan.png", _png(400, 400), save=True)
    site_plan_scale_set(site=site, p1_px=[0, 0], p2_px=[400, 0], distance_m=40.0)  # 10 cm/px, 40×40 m
    with pytest.raises(ValidationError, match="Fit the homography first"):
        cams.camera_overlay(camera=camera)
    cams.camera_pairs_update(camera=camera, pairs=_pairs())
    overlay = cams.camera_overlay(camera=camera)
    assert overlay.shape == (400, 400, 4)
    # Plan (5, 5) m is in view (plan pixel (50, 350) at 10 cm/px, origin bottom-left); plan
    # (5, 39) m is beyond the top of the frame (the frame's top edge sees the ground ~31 m ahead).
    alpha = overlay[:, :, 3]
    assert alpha[350, 50] == 255
    assert alpha[10, 50] == 0
    frame = cams.camera_frame(camera=camera)
    u, v = project(np.array([[5.0, 5.0]]))[0]
    np.testing.assert_allclose(overlay[350, 50, :3], frame[round(v), round(u)], atol=40)


def _traced_lines(dist: np.ndarray) -> list[list[list[float]]]:
    """Straight ground lines (kerbs, stripes) seen through a distorting lens, 12 clicks each."""
    lines = []
    for x in (-7.0, -3.5, 0.0, 3.5, 7.0):  # north-south lines across the view
        plan = np.column_stack([np.full(12, x), np.linspace(-1.0, 20.0, 12)])
        lines.append(project(plan, dist=dist))
    for y in (1.0, 6.0, 14.0):  # east-west lines
        plan = np.column_stack([np.linspace(-9.0, 9.0, 12), np.full(12, y)])
        lines.append(project(plan, dist=dist))

    def in_frame(line: np.ndarray) -> np.ndarray:
        return line[(line[:, 0] > 0) & (line[:, 0] < WIDTH) & (line[:, 1] > 0) & (line[:, 1] < HEIGHT)]

    return [in_frame(line).tolist() for line in lines if len(in_frame(line)) >= 3]


def test_straight_lines_traced_on_a_distorted_frame_give_a_lens_that_straightens_them(camera: Camera) -> None:
    from calibration.services import camera_model_of
    from core.geometry.camera import undistort_points
    from core.geometry.plumb_line import straightness_px

    dist = np.array([-0.3, 0.08, 0.0, 0.0, 0.0])
    lines = _traced_lines(dist)
    fit = cams.camera_intrinsics_from_plumb_lines(camera=camera, lines=lines)
    camera.refresh_from_db()
    assert camera.K is not None
    assert "straight lines (" in camera.intrinsics_source
    assert fit.rms_before_px > 2.0
    assert fit.rms_after_px < 0.1
    model = camera_model_of(camera)
    straightened = [undistort_points(model, np.asarray(line)) for line in lines]
    assert float(np.max(straightness_px(straightened))) < 0.2


def test_too_few_traced_lines_are_refused_and_nothing_is_saved(camera: Camera) -> None:
    with pytest.raises(ValidationError):
        cams.camera_intrinsics_from_plumb_lines(camera=camera, lines=[[[10, 10], [20, 20], [30, 31]]])
    camera.refresh_from_db()
    assert camera.K is None


def test_a_short_clip_of_the_board_calibrates_like_the_photos(site, tmp_path: Path) -> None:
    photos = sorted(OPENCV_DATA.glob("left[0-9][0-9].jpg"))
    if not photos:
        pytest.skip("Debian package opencv-doc is not installed")
    clip = tmp_path / "board.avi"
    writer = cv2.VideoWriter(str(clip), cv2.VideoWriter.fourcc(*"MJPG"), 5, (640, 480))
    for photo in photos:  # each photo held for 2 frames, as a hand-held board would be
        frame = cv2.imread(str(photo))
        writer.write(frame)
        writer.write(frame)
    writer.release()
    camera = site.cameras.get(name="cam2")
    report = cams.camera_intrinsics_from_checkerboard(
        camera=camera,
        images=[SimpleUploadedFile("board.avi", clip.read_bytes())],
        board=(9, 6),
        square_m=0.025,
        fisheye=False,
    )
    camera.refresh_from_db()
    assert report.rms_px < 1.0
    assert len(report.used_views) >= 10
    assert np.asarray(camera.K)[0, 0] == pytest.approx(536.0, rel=0.02)
    assert "views" in camera.intrinsics_source
