"""The scene renderer puts the ground, its markings and the road users where the camera model says."""

from __future__ import annotations

import numpy as np
import pytest

from core.classes import CLASS_INDEX
from simulation.agents import Population
from simulation.cameras import make_rig
from simulation.video.ground import ground_hits, render_background
from simulation.video.plan import PAINT, PlanImage, paint_plan
from simulation.video.recall import camera_recall, true_boxes
from simulation.video.scene import States, VideoSceneConfig, render_frame
from simulation.video.sprites import Person, SpriteBank, Vehicle, composite, load_bank, person_affine

PINHOLE = make_rig(
    "p",
    "pinhole",
    image_size=(320, 180),
    focal_px=190.0,
    dist=[-0.12, 0.02, 0.0, 0.0, 0.0],
    centre=[18.0, 16.0, 10.0],
    target=[-5.0, -4.0, 0.0],
)
FISHEYE = make_rig(
    "f",
    "fisheye",
    image_size=(320, 240),
    focal_px=118.0,
    dist=[0.02, -0.004, 0.0, 0.0],
    centre=[-4.0, 8.0, 10.0],
    target=[4.0, -4.0, 0.0],
)
NO_EFFECTS = VideoSceneConfig(blur_sigma_px=0.0, noise_sigma=0.0)


def _plan_with_square(centre: tuple[float, float], half: float = 0.6) -> PlanImage:
    """A black 80 m plan (5 cm pixels) with one white square of ``2 * half`` m at ``centre``."""
    m = np.array([[0.05, 0.0, -40.0], [0.0, -0.05, 40.0], [0.0, 0.0, 1.0]])
    plan = PlanImage(np.zeros((1600, 1600, 3), np.uint8), m)
    corners = [[centre[0] - half, centre[1] + half], [centre[0] + half, centre[1] - half]]
    (c0, r0), (c1, r1) = plan.plan_to_pixel(corners)
    plan.image[int(r0) : int(r1), int(c0) : int(c1)] = 255
    return plan


@pytest.mark.parametrize("rig", [PINHOLE, FISHEYE], ids=["pinhole", "fisheye"])
@pytest.mark.parametrize("point", [(0.0, 0.0), (-8.0, 5.0), (6.0, -9.0)])
def test_a_painted_plan_point_lands_on_the_pixel_the_camera_model_predicts(rig, point) -> None:
    image = render_background(rig, _plan_with_square(point), supersample=1)
    (u, v), _ = rig.project([point[0], point[1], 0.0])
    assert image[int(v), int(u)].min() > 200, "the square's centre is white where the camera projects it"
    far, _ = rig.project([point[0] + 3.0, point[1] - 3.0, 0.0])
    assert image[int(far[1]), int(far[0])].max() < 30, "4 m away the plan is black"


@pytest.mark.parametrize("rig", [PINHOLE, FISHEYE], ids=["pinhole", "fisheye"])
def test_rays_through_pixels_meet_the_ground_where_those_pixels_project_from(rig) -> None:
    ground = np.array([[0.0, 0.0, 0.0], [-10.0, 6.0, 0.0], [5.0, -12.0, 0.0], [12.0, 3.0, 0.0]])
    px, _ = rig.project(ground)
    assert np.allclose(ground_hits(rig, px), ground, atol=1e-3)
    sky = ground_hits(rig, [[rig.image_size[0] / 2, 1.0]])
    assert np.isnan(sky).all() or np.linalg.norm(sky[0, :2] - rig.centre[:2]) > 100.0


def _bow_px(rig, line: np.ndarray) -> float:
    """Largest distance (px) of a ground line's image from the chord between its ends (in frame)."""
    px, _ = rig.project(line)
    w, h = rig.image_size
    px = px[np.all(np.isfinite(px), axis=1)]
    px = px[(px[:, 0] >= 0) & (px[:, 0] < w) & (px[:, 1] >= 0) & (px[:, 1] < h)]
    a, b = px[0], px[-1]
    d = (b - a) / np.linalg.norm(b - a)
    return float(np.abs(d[0] * (px[:, 1] - a[1]) - d[1] * (px[:, 0] - a[0])).max())


def test_the_fisheye_view_is_really_distorted() -> None:
    line = np.column_stack([np.linspace(-20.0, 20.0, 81), np.full(81, 5.0), np.zeros(81)])  # a straight line
    assert _bow_px(FISHEYE, line) > 15.0, "the fisheye images a straight ground line as a curve"
    assert _bow_px(PINHOLE, line) < 3.0, "the pinhole (mild barrel distortion) nearly straight"
    image = render_background(FISHEYE, _plan_with_square((0.0, 0.0)), supersample=1)
    assert image[0, 0].max() == 0, "corners beyond the image circle are black"
    assert image[-1, -1].max() == 0, "corners beyond the image circle are black"
    # The rendered square follows the lens: where the fisheye model puts it, not where a pinhole would.
    (u, v), _ = FISHEYE.project([-12.0, -8.0, 0.0])
    square = render_background(FISHEYE, _plan_with_square((-12.0, -8.0)), supersample=1)
    k = FISHEYE.model.K
    xc = FISHEYE.R @ (np.array([-12.0, -8.0, 0.0]) - FISHEYE.centre)
    u_pin, v_pin = k[0, 0] * xc[0] / xc[2] + k[0, 2], k[1, 1] * xc[1] / xc[2] + k[1, 2]
    assert square[int(v), int(u)].min() > 200
    assert np.hypot(u - u_pin, v - v_pin) > 20.0


def test_the_plan_painter_follows_the_layout() -> None:
    plan = paint_plan(extent_m=20.0, m_per_px=0.05)

    def colour(x: float, y: float) -> np.ndarray:
        c, r = plan.plan_to_pixel([x, y]).round().astype(int)
        return plan.image[r, c].astype(float)

    stripe, gap = colour(-12.0, -5.75), colour(-12.0, -6.25)
    assert stripe.mean() > gap.mean() + 50, "zebra stripes of the west crosswalk"
    assert np.abs(stripe - PAINT).max() < 100, "zebra stripes of the west crosswalk"
    assert colour(0.0, 0.0).mean() < 110, "asphalt in the middle"
    assert colour(15.0, 15.0)[1] > colour(15.0, 15.0)[0] + 20, "grass beyond the sidewalks is green"
    assert 110 < colour(9.0, 20.0).mean() < 200, "concrete sidewalk"


def _block(h: int, w: int) -> np.ndarray:
    sprite = np.zeros((h, w, 4), np.uint8)
    sprite[..., 2] = 255
    sprite[..., 3] = 255
    return sprite


def test_a_sprite_is_warped_between_the_foot_and_head_points() -> None:
    frame = np.zeros((200, 200, 3), np.uint8)
    foot, head = np.array([100.0, 150.0]), np.array([100.0, 70.0])
    composite(frame, _block(40, 10), person_affine(_block(40, 10), foot, head, mirror=False))
    ys, xs = np.nonzero(frame[..., 2] > 128)
    bottom = ys.max() + 1
    assert abs(bottom - foot[1]) <= 1.5
    assert abs(ys.min() - head[1]) <= 1.5
    assert abs(xs[ys == ys.max()].mean() + 0.5 - foot[0]) <= 2.0


@pytest.mark.parametrize("rig", [PINHOLE, FISHEYE], ids=["pinhole", "fisheye"])
def test_a_rendered_pedestrian_stands_on_its_projected_foot_point(rig) -> None:
    person = CLASS_INDEX["person"]
    pop = Population(
        15.0,
        np.array([person]),
        np.array([[0.5, 0.5, 1.75]]),
        np.zeros(3, np.int64),
        np.arange(3, dtype=np.int64),
        np.array([[2.0, -3.0]] * 3),
        np.zeros(3),
        np.zeros(3),
    )
    bank = SpriteBank((Person((_block(60, 20),), 1),), (Vehicle(_block(20, 40), "side", 1),))
    background = np.zeros((rig.image_size[1], rig.image_size[0], 3), np.uint8)
    frame = render_frame(rig, background, bank, pop, States.of(pop), (), 0.05, np.random.default_rng(0), NO_EFFECTS)
    ys, xs = np.nonzero(frame[..., 2] > 128)
    (fu, fv), (_hu, hv) = rig.project([[2.0, -3.0, 0.0], [2.0, -3.0, 1.75]])[0]
    assert abs(ys.max() + 1 - fv) <= 2.0
    assert abs(ys.min() - hv) <= 2.0
    assert abs(np.median(xs[ys >= ys.max() - 1]) - fu) <= 3.0
    boxes, groups = true_boxes(rig, pop, States.of(pop), 0.05)
    assert groups.tolist() == [0]
    assert boxes[0, 1] <= ys.min() + 2
    assert boxes[0, 3] >= ys.max() - 2


def test_recall_counts_a_matching_detection_and_ignores_tiny_road_users() -> None:
    car = CLASS_INDEX["car"]
    pop = Population(
        15.0,
        np.array([car]),
        np.array([[4.5, 1.8, 1.5]]),
        np.zeros(30, np.int64),
        np.arange(30, dtype=np.int64),
        np.array([[0.0, -5.0]] * 30),
        np.zeros(30),
        np.zeros(30),
    )
    rig = make_rig(
        "c",
        "pinhole",
        image_size=(320, 180),
        focal_px=190.0,
        dist=[0, 0, 0, 0, 0],
        centre=[18.0, 16.0, 10.0],
        target=[-5.0, -4.0, 0.0],
        fps=10.0,
    )
    box, _ = true_boxes(rig, pop, States.of(pop), 0.0)
    records = [{"frame": 0, "objects": [{"class": "car", "box": box[0].tolist()}]}, {"frame": 1, "objects": []}]
    r = camera_recall(rig, pop, States.of(pop), records)
    assert sum(r.in_view["vehicle"]) == 2
    assert sum(r.found["vehicle"]) == 1
    assert r.rate("vehicle") == 0.5
    assert camera_recall(rig, pop, States.of(pop), records, min_height_px=(20.0, 500.0)).in_view["vehicle"] == [0, 0, 0]


def test_the_committed_sprites_are_real_cut_outs_with_alpha() -> None:
    bank = load_bank()
    assert len(bank.people) >= 5
    assert all(len(p.frames) >= 8 for p in bank.people)
    assert {v.view for v in bank.vehicles} == {"front", "rear", "side"}
    for sprite in [*bank.people[0].frames, *(v.image for v in bank.vehicles)]:
        alpha = sprite[..., 3]
        assert 0.3 < np.mean(alpha > 127) < 0.98, "a cut-out: opaque object, transparent surroundings"
