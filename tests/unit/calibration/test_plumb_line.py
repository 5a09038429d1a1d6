"""Tests for core.geometry.plumb_line (lens distortion from traced straight lines)."""

from __future__ import annotations

from types import SimpleNamespace
from typing import Any

import cv2
import numpy as np
import pytest

from core.geometry import CameraModel, GeometryError, distort_points, undistort_points
from core.geometry import plumb_line as plumb_line_module
from core.geometry.lens_maths import radial_fold
from core.geometry.plumb_line import PlumbLineFit, fit_plumb_line, focal_from_hfov, straightness_px

W, H = 1280, 720
CENTRE = np.array([W / 2, H / 2])


def make(kind: str, f: float, dist: list[float]) -> CameraModel:
    cam = CameraModel.create(kind, [[f, 0, W / 2], [0, f, H / 2], [0, 0, 1]], dist, (W, H))
    assert isinstance(cam, CameraModel), cam
    return cam


PINHOLE = make("pinhole", 800.0, [-0.3, 0.08, 0.0, 0.0])
FISHEYE = make("fisheye", 500.0, [0.02, -0.01, 0.002, -0.0005])


def chord(cam: CameraModel, a: np.ndarray, b: np.ndarray, m: int = 30) -> np.ndarray:
    """Raw pixels (m, 2), evenly spaced, of the 3D segment between the rays through raw a and b."""
    und = undistort_points(cam, np.array([a, b]))
    rays = np.column_stack([(und - cam.K[:2, 2]) / cam.fx, np.ones(2)])
    s = np.linspace(0.0, 1.0, 4000)[:, None]
    pts = (1 - s) * rays[0] + s * rays[1]  # a straight 3D line
    if cam.kind == "pinhole":
        raw = distort_points(cam, pts[:, :2] / pts[:, 2:3] * cam.fx + cam.K[:2, 2])
    else:
        raw = cv2.fisheye.projectPoints(pts.reshape(-1, 1, 3), np.zeros(3), np.zeros(3), cam.K, cam.dist)[0]
        raw = np.asarray(raw, dtype=np.float64).reshape(-1, 2)
    raw = raw[(raw[:, 0] >= 0) & (raw[:, 0] <= W) & (raw[:, 1] >= 0) & (raw[:, 1] <= H)]
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(raw, axis=0), axis=1))])
    return raw[np.searchsorted(arc, np.linspace(0.0, arc[-1], m)).clip(0, len(raw) - 1)]


def traces(cam: CameraModel, n: int = 12, seed: int = 0, noise: float = 0.5) -> list[np.ndarray]:
    """n straight world lines running from one image edge to another, with clicking noise."""
    rng = np.random.default_rng(seed)
    out = []
    for i in range(n):
        ends = []
        for side in (i % 4, (i % 4 + 1 + int(rng.integers(0, 3))) % 4):
            t = rng.uniform(0.02, 0.98)
            ends.append(np.array([(t * W, 4.0), (W - 4.0, t * H), (t * W, H - 4.0), (4.0, t * H)][side]))
        line = chord(cam, ends[0], ends[1])
        out.append(np.clip(line + rng.normal(0.0, noise, line.shape), 0, [W, H]))
    return out


def image_grid(nx: int = 65, ny: int = 37) -> np.ndarray:
    u, v = np.meshgrid(np.linspace(0, W, nx), np.linspace(0, H, ny))
    return np.column_stack([u.ravel(), v.ravel()])


def fit(lines: list[np.ndarray], kind: str = "pinhole", **kwargs: Any) -> PlumbLineFit:
    result = fit_plumb_line(lines, (W, H), kind, **kwargs)  # type: ignore[arg-type]
    assert isinstance(result, PlumbLineFit), result
    return result


def undistortion_error(true: CameraModel, fitted: CameraModel, pts: np.ndarray) -> np.ndarray:
    return np.linalg.norm(undistort_points(fitted, pts) - undistort_points(true, pts), axis=1)


def ray_error(true: CameraModel, fitted: CameraModel, pts: np.ndarray) -> np.ndarray:
    """Raw-pixel distance between a pixel and where the true lens puts the fitted ray."""
    return np.linalg.norm(distort_points(true, undistort_points(fitted, pts)) - pts, axis=1)


# --------------------------------------------------------------------------------------------
# Recovery
# --------------------------------------------------------------------------------------------


def test_pinhole_traces_give_an_undistortion_within_about_a_pixel_across_the_image() -> None:
    result = fit(traces(PINHOLE))
    grid = image_grid()
    err = undistortion_error(PINHOLE, result.camera, grid)
    central = np.linalg.norm(grid - CENTRE, axis=1) < 360
    assert np.percentile(err, 95) <= 1.0
    assert err.max() <= 1.5
    assert err[central].max() <= 0.3
    assert result.rms_before_px > 5.0
    assert result.rms_after_px < 0.6  # noise is 0.5 px
    assert result.camera.kind == "pinhole"
    assert result.camera.dist.shape == (4,)
    assert result.focal_source == "fov_prior"
    assert result.camera.fx == pytest.approx(640.0)


def test_fisheye_traces_give_rays_within_about_a_pixel_across_the_image() -> None:
    result = fit(traces(FISHEYE), "fisheye")
    grid = image_grid()
    assert ray_error(FISHEYE, result.camera, grid).max() <= 1.5
    central = np.linalg.norm(grid - CENTRE, axis=1) < 360  # within about 43 degrees off-axis
    assert undistortion_error(FISHEYE, result.camera, grid[central]).max() <= 1.0
    assert result.rms_before_px > 15.0
    assert result.rms_after_px < 0.6
    assert result.camera.dist.shape == (4,)
    assert result.parameter_names == ("k1", "k2")


@pytest.mark.parametrize("camera", [pytest.param(PINHOLE, id="pinhole"), pytest.param(FISHEYE, id="fisheye")])
def test_every_one_of_twenty_random_sets_of_eight_traces_is_fitted(camera: CameraModel) -> None:
    # Regression: started from zero, the OpenCV model stalled past a fold in about 1 in 3 sets.
    grid = image_grid(33, 19)
    worst = 0.0
    for seed in range(20):
        result = fit_plumb_line(traces(camera, n=8, seed=seed), (W, H), camera.kind)
        assert isinstance(result, PlumbLineFit), (seed, result)
        worst = max(worst, float(ray_error(camera, result.camera, grid).max()))
    assert worst <= 3.0  # raw pixels, the worst of 20 sets of only 8 traces


def test_noise_free_pinhole_traces_are_fitted_exactly() -> None:
    result = fit(traces(PINHOLE, noise=0.0), focal_px=800.0)
    assert undistortion_error(PINHOLE, result.camera, image_grid()).max() < 0.01
    np.testing.assert_allclose(result.camera.dist, PINHOLE.dist, atol=1e-4)
    assert result.rms_after_px < 0.01
    assert result.focal_source == "given"


def test_the_pinhole_focal_length_changes_the_coefficients_but_not_the_pixel_map() -> None:
    lines = traces(PINHOLE, seed=3)
    prior, given = fit(lines), fit(lines, focal_px=800.0)
    grid = image_grid()
    diff = np.linalg.norm(undistort_points(prior.camera, grid) - undistort_points(given.camera, grid), axis=1)
    assert diff.max() < 0.05
    assert given.camera.dist[0] / prior.camera.dist[0] == pytest.approx((800.0 / 640.0) ** 2, rel=1e-3)


def test_refining_the_fisheye_focal_length_forgets_the_prior_but_only_roughly_finds_the_truth() -> None:
    # f trades off with k1: over random trace sets the fit lands within 3 % or about 10 % high.
    lines = traces(FISHEYE, n=16, seed=1)
    wide, narrow = (fit(lines, "fisheye", hfov_deg=h, fit_focal=True) for h in (160.0, 140.0))
    assert focal_from_hfov("fisheye", W, 160.0) == pytest.approx(458.4, abs=0.1)
    assert wide.focal_source == "fitted"
    assert wide.parameter_names == ("k1", "k2", "f")
    assert wide.camera.fx == pytest.approx(narrow.camera.fx, rel=0.01)
    assert wide.camera.fx == pytest.approx(500.0, rel=0.12)
    assert 0 < wide.parameter_std[-1] < 50.0
    assert ray_error(FISHEYE, wide.camera, image_grid()).max() <= 1.5


def test_tangential_terms_are_fitted_when_asked() -> None:
    true = make("pinhole", 800.0, [-0.3, 0.08, 0.004, -0.003])
    lines = traces(true, n=16)
    radial, full = fit(lines), fit(lines, tangential=True)
    grid = image_grid()
    assert np.percentile(undistortion_error(true, radial.camera, grid), 95) > 10.0
    assert np.percentile(undistortion_error(true, full.camera, grid), 95) < 3.0
    assert full.parameter_names == ("k1", "k2", "p1", "p2")
    assert full.rms_after_px < radial.rms_after_px


def test_one_badly_clicked_point_barely_moves_the_fit() -> None:
    lines = traces(PINHOLE)
    lines[0][10] += [0.0, 25.0]
    result = fit(lines)
    assert np.percentile(undistortion_error(PINHOLE, result.camera, image_grid()), 95) <= 1.0
    assert result.line_rms_after_px[0] > 3 * np.median(result.line_rms_after_px)


def test_a_given_principal_point_is_used_and_a_wrong_one_leaves_the_lines_bent() -> None:
    off_centre = CameraModel.create("pinhole", [[800, 0, 680], [0, 800, 340], [0, 0, 1]], [-0.3, 0.08, 0, 0], (W, H))
    assert isinstance(off_centre, CameraModel)
    lines = traces(off_centre)
    given = fit(lines, principal_point=(680.0, 340.0))
    assumed = fit(lines)
    assert given.camera.principal_point == (680.0, 340.0)
    assert np.percentile(undistortion_error(off_centre, given.camera, image_grid()), 95) <= 1.0
    assert given.rms_after_px < 0.6 < 2 * given.rms_after_px < assumed.rms_after_px


def test_three_radial_terms_give_a_five_coefficient_pinhole() -> None:
    result = fit(traces(PINHOLE), n_radial=3)
    assert result.parameter_names == ("k1", "k2", "k3")
    assert result.camera.dist.shape == (5,)
    assert result.camera.dist[2] == result.camera.dist[3] == 0.0


def test_a_fisheye_whose_corners_are_beyond_ninety_degrees_warns() -> None:
    wide = make("fisheye", 440.0, [0.02, -0.01, 0.002, -0.0005])  # corners about 93 degrees off-axis
    rng = np.random.default_rng(0)
    lines = []
    for i in range(10):  # traces between edge points well away from the corners
        ends = []
        for side in (i % 4, (i % 4 + 1 + int(rng.integers(0, 3))) % 4):
            t = rng.uniform(0.3, 0.7)
            ends.append(np.array([(t * W, 4.0), (W - 4.0, t * H), (t * W, H - 4.0), (4.0, t * H)][side]))
        lines.append(chord(wide, *ends) + rng.normal(0, 0.3, (30, 2)))
    result = fit(lines, "fisheye", focal_px=440.0)
    assert any("90 degrees" in w for w in result.warnings)
    assert np.all(np.isnan(undistort_points(result.camera, [[0.0, 0.0], [W, H]])))


def test_the_report_has_one_residual_and_sensitivity_per_line() -> None:
    result = fit(traces(PINHOLE, n=7))
    for arr in (result.line_rms_before_px, result.line_rms_after_px, result.line_sensitivity_px):
        assert arr.shape == (7,)
        assert np.all(np.isfinite(arr))
    assert result.parameter_std.shape == (2,)
    assert np.all(result.parameter_std > 0)
    assert 0.9 < result.coverage <= 1.0
    weak = np.nonzero(result.line_sensitivity_px < plumb_line_module.MIN_LINE_SENSITIVITY_PX)[0].tolist()
    expected = (f"Lines {weak} hardly constrain the distortion (too short or too central).",) if weak else ()
    assert result.warnings == expected


def test_traces_that_miss_the_corners_warn_that_the_corners_are_extrapolated() -> None:
    rng = np.random.default_rng(5)
    lines = []
    for _ in range(8):  # chords of a 450 px circle around the centre
        a = rng.uniform(0, 2 * np.pi)
        b = a + rng.uniform(1.2, 2.5)
        ends = [CENTRE + 450 * np.array([np.cos(t), np.sin(t) * 0.75]) for t in (a, b)]
        lines.append(chord(PINHOLE, *ends) + rng.normal(0, 0.3, (30, 2)))
    result = fit(lines)
    assert result.coverage < 0.8
    assert any("extrapolated" in w for w in result.warnings)


# --------------------------------------------------------------------------------------------
# Geometry errors
# --------------------------------------------------------------------------------------------

GOOD = traces(PINHOLE, n=4)


@pytest.mark.parametrize(
    ("lines", "kwargs", "code", "words"),
    [
        ([], {}, "too_few_lines", ["At least 2"]),
        (GOOD[:1], {}, "too_few_lines", ["got 1"]),
        ([GOOD[0], GOOD[1][:2]], {}, "too_few_points", ["Line 1", "2 points"]),
        ([GOOD[0], np.where(np.arange(30)[:, None] == 3, np.nan, GOOD[1])], {}, "non_finite", ["Line 1", "NaN"]),
        ([GOOD[0], GOOD[1] + [0.0, 2000.0]], {}, "outside_image", ["outside"]),
        ([GOOD[0], np.tile([[300.0, 200.0]], (5, 1))], {}, "degenerate_line", ["shorter"]),
        (GOOD, {"fit_focal": True}, "not_identifiable", ["focal length cannot be fitted"]),
        (GOOD, {"tangential": True, "kind": "fisheye"}, "bad_option", ["no tangential"]),
        (GOOD, {"n_radial": 0}, "bad_option", ["n_radial"]),
        (GOOD, {"n_radial": 4}, "bad_option", ["1..3"]),
        (GOOD, {"kind": "omnidir"}, "bad_kind", ["Unknown camera model"]),
        (GOOD, {"noise_px": 0.0}, "bad_option", ["noise_px"]),
        (GOOD, {"focal_px": float("nan")}, "bad_focal_length", ["focal_px"]),
        (GOOD, {"hfov_deg": 200.0}, "bad_fov", ["hfov_deg"]),
        (GOOD, {"principal_point": (-5.0, 100.0)}, "principal_point_outside", ["outside"]),
        (GOOD, {"kind": "fisheye", "focal_px": 300.0}, "bad_fov", ["90 degrees"]),
    ],
)
def test_bad_input_raises_a_geometry_error_that_says_what_to_do(
    lines: list[np.ndarray], kwargs: dict[str, Any], code: str, words: list[str]
) -> None:
    kind = kwargs.pop("kind", "pinhole")
    with pytest.raises(GeometryError) as raised:
        fit_plumb_line(lines, (W, H), kind, **kwargs)
    assert raised.value.code == code, raised.value
    for word in words:
        assert word in raised.value.message


def test_lines_through_the_centre_cannot_constrain_the_distortion() -> None:
    # Radial distortion leaves lines through the principal point straight, whatever the lens.
    diagonals = [np.linspace(CENTRE - d, CENTRE + d, 20) for d in ([600, 300], [-600, 300], [0, 350], [600, 0])]
    with pytest.raises(GeometryError) as raised:
        fit_plumb_line(diagonals, (W, H))
    assert raised.value.code == "uninformative_lines"
    assert "centre" in raised.value.message


def test_short_lines_near_the_centre_cannot_constrain_the_distortion() -> None:
    short = [CENTRE + np.linspace([-40, dy], [40, dy], 10) for dy in (-30, 0, 30)]
    with pytest.raises(GeometryError) as raised:
        fit_plumb_line(short, (W, H))
    assert raised.value.code == "uninformative_lines"


def test_a_lens_that_folds_inside_the_frame_is_rejected_as_non_monotonic() -> None:
    # k1 = -0.6 at f = 640: the radial map peaks about 318 px from the centre, inside the image.
    folding = make("pinhole", 640.0, [-0.6, 0.0, 0.0, 0.0])
    rng = np.random.default_rng(0)
    lines = []
    for _ in range(10):
        a = rng.uniform(0, 2 * np.pi)
        b = a + rng.uniform(1.0, 2.5)
        ends = [CENTRE + 300 * np.array([np.cos(t), np.sin(t)]) for t in (a, b)]
        lines.append(chord(folding, *ends) + rng.normal(0, 0.3, (30, 2)))
    with pytest.raises(GeometryError) as raised:
        fit_plumb_line(lines, (W, H), focal_px=640.0, n_radial=1)
    assert raised.value.code == "non_monotonic"
    assert "not monotonic" in raised.value.message
    assert "318 px" in raised.value.message


def test_a_fit_that_does_not_converge_is_reported(monkeypatch: pytest.MonkeyPatch) -> None:
    def stalled(fun: Any, x0: np.ndarray, **kwargs: Any) -> SimpleNamespace:
        message = "The maximum number of function evaluations is exceeded."
        return SimpleNamespace(success=False, x=x0, jac=None, message=message)

    monkeypatch.setattr(plumb_line_module, "least_squares", stalled)
    with pytest.raises(GeometryError) as raised:
        fit_plumb_line(GOOD, (W, H))
    assert raised.value.code == "not_converged"
    assert "maximum number" in raised.value.message


@pytest.mark.parametrize(
    ("kind", "dist", "rd_max", "folds"),
    [
        ("pinhole", [-0.6, 0.0, 0.0, 0.0], 1.0, True),
        ("pinhole", [-0.6, 0.0, 0.0, 0.0], 0.4, False),
        ("pinhole", [-0.3, 0.08, 0.0, 0.0], 1.2, False),
        ("fisheye", [0.02, -0.01, 0.002, -0.0005], 1.5, False),
        ("fisheye", [-0.3, 0.0, 0.0, 0.0], 1.5, True),
    ],
)
def test_the_radial_fold_check_finds_folds_inside_the_radius_only(
    kind: str, dist: list[float], rd_max: float, folds: bool
) -> None:
    fold = radial_fold(kind, np.array(dist), rd_max)  # type: ignore[arg-type]
    assert (fold is not None) == folds
    if fold is not None:
        assert 0 < fold < rd_max


# --------------------------------------------------------------------------------------------
# Straightness helper
# --------------------------------------------------------------------------------------------


def test_straightness_of_no_lines_is_an_empty_array() -> None:
    out = straightness_px([])
    assert out.shape == (0,)
    assert out.dtype == np.float64


def test_straightness_is_the_rms_distance_to_the_best_fit_line() -> None:
    zigzag = [[0, 1], [1, -1], [2, -1], [3, 1]]  # symmetric: the best-fit line is y = 0
    straight = np.linspace([10, 10], [200, 90], 7)
    np.testing.assert_allclose(straightness_px([zigzag, straight]), [1.0, 0.0], atol=1e-9)


def test_straightness_rejects_a_line_without_points() -> None:
    with pytest.raises(ValueError, match="at least one point"):
        straightness_px([np.zeros((0, 2))])
