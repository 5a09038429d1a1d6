"""Lens distortion without a calibration target: the plumb-line method.

The user traces polylines on a raw frame along features that are straight in the world (curbs,
lane lines, crosswalk stripes, poles). :func:`fit_plumb_line` fits the distortion coefficients so
that the *undistorted* points of every trace lie on a straight line.

What straight lines can and cannot tell
---------------------------------------
* The principal point is fixed (the image centre unless given): with traces only, it trades off
  against the distortion coefficients.
* Pinhole (``k1 k2 [k3]``, optionally ``p1 p2``): in pixels the radial map is
  ``r_d = r_u (1 + k1 (r_u/f)^2 + k2 (r_u/f)^4 + ...)``, so only ``k1/f^2``, ``k2/f^4``, ... are
  identifiable and the focal length is **not**. ``f`` is given, or taken from a horizontal
  field-of-view prior ``f = (W/2) / tan(hfov/2)`` (default 90 degrees). Any ``f`` gives the same
  raw -> undistorted pixel map (so the same plan homographies); only the reported coefficients
  and field of view differ. Give ``f`` from the lens data sheet if a full pose is wanted.
* Fisheye (OpenCV model ``r_d = f theta (1 + k1 theta^2 + ...)``, ``r_u = f tan theta``): ``f``
  is only weakly identifiable (it trades off with ``k1``). It is given, or taken from the
  equidistant prior ``f = W / hfov`` (hfov in radians), by default such that the image corners
  are 85 degrees off-axis (170 degrees across the diagonal); ``fit_focal=True`` refines it, which
  works with few coefficients (``n_radial`` <= 2).
* A line through the principal point stays straight under any radial distortion and constrains
  nothing; so does a short line near the centre. Long traces near the image edges constrain most.

Residuals are the perpendicular distances of undistorted points to each trace's total-least-
squares line, divided by the undistortion's magnification across the line at that point, so
they are in raw pixels (else the fit would favour shrinking the image edges), under a soft-L1
loss. The fit runs in two stages: an explicit undistortion polynomial (smooth everywhere), then
the OpenCV model started from its conversion (started from zero, the OpenCV model can step
past a fold of its radial map, where points cannot be undistorted, and stall there). The lens
maths of both stages (the models inverted, their magnifications, the conversion) is in
:mod:`.lens_maths`.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np
import numpy.typing as npt
from scipy.optimize import least_squares

from .camera import CameraKind, CameraModel, FloatArray, GeometryError, as_points
from .lens_maths import LensOutput, explicit_to_opencv, radial_fold, undistort_explicit, undistort_normalized

IndexArray = npt.NDArray[np.intp]
FocalSource = Literal["given", "fov_prior", "fitted"]

MIN_LINES = 2
MIN_POINTS_PER_LINE = 3
#: Traces whose raw extent is shorter than this (pixels) are rejected as degenerate.
MIN_LINE_LENGTH_PX = 10.0
#: A trace is informative if a reference radial distortion that moves the farthest image corner
#: by :data:`REFERENCE_DISTORTION` of its radius bends it by at least this RMS (pixels).
MIN_LINE_SENSITIVITY_PX = 0.25
REFERENCE_DISTORTION = 0.05
#: Warn when the traces reach less than this fraction of the principal point - corner radius.
MIN_COVERAGE = 0.8
DEFAULT_PINHOLE_HFOV_DEG = 90.0
#: Without focal_px or hfov_deg, a fisheye's prior puts the image corners this far off-axis.
DEFAULT_FISHEYE_CORNER_DEG = 85.0
DEFAULT_N_RADIAL: dict[CameraKind, int] = {"pinhole": 2, "fisheye": 2}
MAX_N_RADIAL: dict[CameraKind, int] = {"pinhole": 3, "fisheye": 4}
_PENALTY_PX = 100.0  # residual of a point a trial model cannot undistort


@dataclass(frozen=True, eq=False)
class PlumbLineFit:
    """Result of :func:`fit_plumb_line`.

    Attributes:
        camera: fitted :class:`CameraModel` (``K`` with the given, prior or fitted focal length).
        rms_before_px: RMS distance of the raw points to their best-fit lines, pixels.
        rms_after_px: the same after undistortion, in raw pixels (see module docstring).
        line_rms_before_px: (L,) per-trace RMS before, pixels.
        line_rms_after_px: (L,) per-trace RMS after, pixels.
        line_sensitivity_px: (L,) how much the reference distortion bends each trace, pixels;
            below :data:`MIN_LINE_SENSITIVITY_PX` a trace hardly constrains the distortion.
        parameter_names: the fitted parameters, e.g. ``("k1", "k2")`` or ``("k1", "k2", "f")``.
        parameter_std: (P,) approximate standard errors of those (Gauss-Newton; ``f`` in px).
        coverage: largest distance of a traced point from the principal point, as a fraction
            of the distance to the farthest image corner; beyond it the model extrapolates.
        focal_source: ``"given"``, ``"fov_prior"`` or ``"fitted"``.
        warnings: notes that do not prevent use of the result.
    """

    camera: CameraModel
    rms_before_px: float
    rms_after_px: float
    line_rms_before_px: FloatArray
    line_rms_after_px: FloatArray
    line_sensitivity_px: FloatArray
    parameter_names: tuple[str, ...]
    parameter_std: FloatArray
    coverage: float
    focal_source: FocalSource
    warnings: tuple[str, ...]


def focal_from_hfov(kind: CameraKind, width_px: float, hfov_deg: float) -> float:
    """Focal length (pixels) from a horizontal field of view (degrees).

    Pinhole: ``(W/2) / tan(hfov/2)``; fisheye (equidistant ``r = f theta``): ``W / hfov_rad``.
    """
    half = np.radians(hfov_deg) / 2.0
    return float(width_px / 2.0 / (np.tan(half) if kind == "pinhole" else half))


def _line_fit(pts: FloatArray, starts: IndexArray) -> tuple[FloatArray, FloatArray]:
    """Total least squares per trace of ``pts`` (N, 2), traces starting at rows ``starts`` (L,).

    Returns each point's signed distance to its trace's line (N,) and that line's unit normal
    (N, 2), in the units of ``pts``.
    """
    counts = np.diff(np.append(starts, pts.shape[0]))
    idx = np.repeat(np.arange(starts.size), counts)
    c = pts - (np.add.reduceat(pts, starts, axis=0) / counts[:, None])[idx]
    sxx, syy = np.add.reduceat(c[:, 0] ** 2, starts), np.add.reduceat(c[:, 1] ** 2, starts)
    angle = 0.5 * np.arctan2(2.0 * np.add.reduceat(c[:, 0] * c[:, 1], starts), sxx - syy)
    normal = np.stack([-np.sin(angle), np.cos(angle)], axis=1)[idx]  # normal to the major axis
    return np.sum(c * normal, axis=1), normal


def _per_line_rms(dist: FloatArray, starts: IndexArray) -> FloatArray:
    counts = np.diff(np.append(starts, dist.size))
    return np.asarray(np.sqrt(np.add.reduceat(dist**2, starts) / counts), dtype=np.float64)


def _stack(lines: Sequence[FloatArray]) -> tuple[FloatArray, IndexArray]:
    starts = np.cumsum([0] + [p.shape[0] for p in lines[:-1]]).astype(np.intp)
    return np.vstack(lines), starts


def straightness_px(lines: Sequence[npt.ArrayLike]) -> FloatArray:
    """(L,) RMS distance (pixels) of each polyline's points (M_i >= 1, 2) to its best-fit line."""
    if len(lines) == 0:
        return np.zeros(0, dtype=np.float64)
    pts = [as_points(line, "line") for line in lines]
    if any(p.shape[0] == 0 for p in pts):
        raise ValueError("every line needs at least one point")
    raw, starts = _stack(pts)
    return _per_line_rms(_line_fit(raw, starts)[0], starts)


def _sensitivity(raw: FloatArray, starts: IndexArray, centre: FloatArray, r_max: float) -> FloatArray:
    """(L,) RMS bend (px) of each trace, straightened, under the reference radial distortion."""
    dist, normal = _line_fit(raw, starts)
    straight = raw - dist[:, None] * normal
    rel2 = np.sum(((straight - centre) / r_max) ** 2, axis=1)
    bent = centre + (straight - centre) * (1.0 + REFERENCE_DISTORTION * rel2)[:, None]
    return _per_line_rms(_line_fit(bent, starts)[0], starts)


def _residuals(lens: LensOutput, f: float, raw: FloatArray, starts: IndexArray, centre: FloatArray) -> FloatArray:
    """Distances (N,) of undistorted points to their traces' lines, in raw pixels.

    A raw displacement across the line is magnified by ``m_r`` along the radius and ``m_t``
    across it; dividing by that keeps the residuals at the clicking noise. Points the lens map
    cannot undistort get a large constant residual.
    """
    und, ok, m_r, m_t = lens
    offset = raw - centre
    radial = offset / np.maximum(np.hypot(offset[:, 0], offset[:, 1]), 1e-12)[:, None]
    dist, normal = _line_fit(np.where(ok[:, None], und * f + centre, raw), starts)
    n_r2 = np.clip(np.sum(normal * radial, axis=1) ** 2, 0.0, 1.0)
    gain = np.sqrt(m_r**2 * n_r2 + m_t**2 * (1.0 - n_r2))
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.asarray(np.where(ok & (gain > 0), dist / gain, _PENALTY_PX), dtype=np.float64)


def _solve(
    residuals: Callable[[FloatArray], FloatArray], x0: FloatArray, noise_px: float
) -> tuple[FloatArray, FloatArray] | str:
    """Soft-L1 trust-region fit: (parameters, Jacobian), or the solver's message on failure."""
    sol = least_squares(residuals, x0, loss="soft_l1", f_scale=noise_px, x_scale="jac", max_nfev=100 * (x0.size + 1))
    if not sol.success or not np.all(np.isfinite(sol.x)):
        return str(sol.message)
    return np.asarray(sol.x, dtype=np.float64), np.asarray(sol.jac, dtype=np.float64)


def _check_options(kind: str, n_rad: int, tangential: bool, fit_focal: bool, noise_px: float) -> None:
    if kind not in ("pinhole", "fisheye"):
        raise GeometryError("bad_kind", f"Unknown camera model {kind!r}; use 'pinhole' or 'fisheye'.")
    most = MAX_N_RADIAL["pinhole" if kind == "pinhole" else "fisheye"]
    if not 1 <= n_rad <= most:
        raise GeometryError("bad_option", f"n_radial must be 1..{most} for a {kind} camera.")
    if kind == "fisheye" and tangential:
        raise GeometryError("bad_option", "The fisheye model has no tangential terms; use tangential=False.")
    if kind == "pinhole" and fit_focal:
        raise GeometryError(
            "not_identifiable",
            "A pinhole focal length cannot be fitted from straight lines (it trades off exactly with "
            "k1, k2); give focal_px or hfov_deg instead.",
        )
    if not (np.isfinite(noise_px) and noise_px > 0):
        raise GeometryError("bad_option", "noise_px must be a positive number of pixels.")


def _initial_focal(
    kind: CameraKind, focal_px: float | None, hfov_deg: float | None, width: int, r_max: float
) -> tuple[float, FocalSource]:
    if focal_px is not None:
        if not (np.isfinite(focal_px) and focal_px > 0):
            raise GeometryError("bad_focal_length", f"focal_px must be a positive number of pixels, got {focal_px!r}.")
        return float(focal_px), "given"
    if hfov_deg is None:
        if kind == "pinhole":
            return focal_from_hfov(kind, width, DEFAULT_PINHOLE_HFOV_DEG), "fov_prior"
        return r_max / np.radians(DEFAULT_FISHEYE_CORNER_DEG), "fov_prior"
    limit = 180.0 if kind == "pinhole" else 360.0
    if not (np.isfinite(hfov_deg) and 0.0 < hfov_deg < limit):
        raise GeometryError("bad_fov", f"hfov_deg must be in (0, {limit:g}) degrees for a {kind} camera.")
    return focal_from_hfov(kind, width, hfov_deg), "fov_prior"


def _check_lines(lines: Sequence[npt.ArrayLike], width: int, height: int) -> list[FloatArray]:
    if len(lines) < MIN_LINES:
        raise GeometryError(
            "too_few_lines",
            f"At least {MIN_LINES} traced lines are needed, got {len(lines)}; trace curbs, lane lines "
            "or poles, preferably long ones near the image edges.",
        )
    try:
        pts = [as_points(line, f"line {i}") for i, line in enumerate(lines)]
    except ValueError as exc:
        raise GeometryError("bad_shape", f"{exc}; pass each line as (x, y) rows.") from exc
    for i, p in enumerate(pts):
        if p.shape[0] < MIN_POINTS_PER_LINE:
            raise GeometryError(
                "too_few_points",
                f"Line {i} has {p.shape[0]} points; each line needs at least {MIN_POINTS_PER_LINE} "
                "(click along the whole feature, not only its ends).",
            )
        if not np.all(np.isfinite(p)):
            raise GeometryError("non_finite", f"Line {i} contains NaN or infinite coordinates; re-trace it.")
        if np.any(p < -0.5) or np.any(p[:, 0] > width + 0.5) or np.any(p[:, 1] > height + 0.5):
            raise GeometryError("outside_image", f"Line {i} has points outside the {width}x{height} image.")
        if float(np.max(np.linalg.norm(p - p[0], axis=1))) < MIN_LINE_LENGTH_PX:
            raise GeometryError("degenerate_line", f"Line {i} is shorter than {MIN_LINE_LENGTH_PX:g} pixels.")
    return pts


@dataclass(frozen=True, eq=False)
class _Traces:
    """The stacked traces of one fit and how its parameter vector maps to a lens.

    Attributes:
        kind: the lens model.
        n_rad: number of radial coefficients fitted.
        tangential: whether p1, p2 are fitted (pinhole only).
        fit_focal: whether the last parameter is ``log(f / f0)`` (fisheye only).
        f0: the given or prior focal length, pixels.
        raw: (N, 2) raw pixels of all traces, stacked.
        starts: (L,) row of ``raw`` where each trace starts.
        centre: (2,) principal point, pixels.
    """

    kind: CameraKind
    n_rad: int
    tangential: bool
    fit_focal: bool
    f0: float
    raw: FloatArray
    starts: IndexArray
    centre: FloatArray

    def focal(self, p: FloatArray) -> float:
        """Focal length (pixels) of the parameters ``p`` (P,) of either stage."""
        return self.f0 * float(np.exp(p[-1])) if self.fit_focal else self.f0

    def unpack(self, p: FloatArray) -> tuple[float, FloatArray]:
        """Parameters (P,) -> (focal length px, OpenCV coefficients (5,) pinhole or (4,) fisheye)."""
        kind, n_rad = self.kind, self.n_rad
        coeffs = np.zeros(5 if kind == "pinhole" else 4)
        coeffs[: min(n_rad, 2 if kind == "pinhole" else 4)] = p[: min(n_rad, 2 if kind == "pinhole" else 4)]
        if kind == "pinhole" and n_rad == 3:
            coeffs[4] = p[2]
        if self.tangential:
            coeffs[2:4] = p[n_rad : n_rad + 2]
        return self.focal(p), coeffs

    def opencv_residuals(self, p: FloatArray) -> FloatArray:
        """(N,) residuals (raw pixels) of the OpenCV model with parameters ``p`` (P,): stage 2."""
        f, coeffs = self.unpack(p)
        lens = undistort_normalized(self.kind, coeffs, (self.raw - self.centre) / f)
        return _residuals(lens, f, self.raw, self.starts, self.centre)

    def explicit_residuals(self, q: FloatArray) -> FloatArray:
        """(N,) residuals (raw pixels) of the explicit polynomial with parameters ``q`` (n_rad [+ 1],): stage 1."""
        f = self.focal(q)
        lens = undistort_explicit(self.kind, q[: self.n_rad], (self.raw - self.centre) / f)
        return _residuals(lens, f, self.raw, self.starts, self.centre)


def fit_plumb_line(
    lines: Sequence[npt.ArrayLike],
    image_size: tuple[int, int],
    kind: CameraKind = "pinhole",
    *,
    focal_px: float | None = None,
    hfov_deg: float | None = None,
    principal_point: tuple[float, float] | None = None,
    n_radial: int | None = None,
    tangential: bool = False,
    fit_focal: bool = False,
    noise_px: float = 1.0,
) -> PlumbLineFit:
    """Fit lens distortion so that traced world-straight lines become straight.

    Args:
        lines: L >= 2 traces, each an (M_i >= 3, 2) array of raw image pixels.
        image_size: ``(width, height)`` of the raw frame, pixels.
        kind: ``"pinhole"`` (k1 k2 [k3], optionally p1 p2) or ``"fisheye"`` (k1..k4 or fewer).
        focal_px: known focal length, pixels; else a prior (see module docstring).
        hfov_deg: horizontal field-of-view prior, degrees (see :func:`focal_from_hfov`).
        principal_point: ``(cx, cy)`` pixels; default the image centre.
        n_radial: radial coefficients to fit (pinhole 1..3, fisheye 1..4; default 2 for both).
        tangential: also fit p1, p2 (pinhole only).
        fit_focal: refine the focal length (fisheye only; a pinhole's is not identifiable).
        noise_px: expected clicking noise, pixels: the scale of the soft-L1 loss.

    Returns:
        :class:`PlumbLineFit`.

    Raises:
        GeometryError: bad options, fewer than 2 lines or 3 points per line, NaN, points outside
            the image, traces too short or central to constrain the distortion, no convergence,
            or a radial map that is not monotonic over the image.
    """
    n_rad = DEFAULT_N_RADIAL.get(kind, 2) if n_radial is None else int(n_radial)
    _check_options(kind, n_rad, tangential, fit_focal, noise_px)
    width, height, centre = _frame(image_size, principal_point)
    corners = np.array([[0, 0], [width, 0], [0, height], [width, height]], dtype=np.float64)
    r_max = float(np.max(np.linalg.norm(corners - centre, axis=1)))
    f0, source = _initial_focal(kind, focal_px, hfov_deg, width, r_max)
    raw, starts = _stack(_check_lines(lines, width, height))
    traces = _Traces(kind, n_rad, tangential, fit_focal, f0, raw, starts, centre)
    names = [f"k{i + 1}" for i in range(n_rad)] + ["p1", "p2"] * tangential + ["f"] * fit_focal
    sensitivity = _sensitivity(raw, starts, centre, r_max)
    _check_constraining(traces, sensitivity, len(names))
    solved = _solve_two_stage(traces, len(names), r_max, noise_px)
    if isinstance(solved, str):
        raise GeometryError("not_converged", f"The distortion fit did not converge ({solved}); trace more lines.")
    camera = _fitted_camera(traces, solved[0], r_max, (width, height))
    return _plumb_line_fit(traces, camera, solved, tuple(names), sensitivity, r_max, source)


def _frame(image_size: tuple[int, int], principal_point: tuple[float, float] | None) -> tuple[int, int, FloatArray]:
    """``(width, height, centre)``: the image size in pixels and the (2,) principal point in pixels (default
    the image centre); a :class:`GeometryError` if either is invalid or the point lies outside the image."""
    try:
        width, height = (int(v) for v in image_size)
    except (TypeError, ValueError):
        raise GeometryError("bad_image_size", "image_size must be a (width, height) pair of pixels.") from None
    if width <= 0 or height <= 0:
        raise GeometryError("bad_image_size", f"image_size must be positive, got {tuple(image_size)}.")
    centre = np.asarray(principal_point if principal_point is not None else (width / 2, height / 2), dtype=float)
    if centre.shape != (2,) or not np.all(np.isfinite(centre)):
        raise GeometryError("bad_principal_point", "principal_point must be two finite pixel values.")
    if not (0 <= centre[0] <= width and 0 <= centre[1] <= height):
        raise GeometryError("principal_point_outside", f"Principal point {tuple(centre)} lies outside the image.")
    return width, height, centre


def _check_constraining(traces: _Traces, sensitivity: FloatArray, n_params: int) -> None:
    """Check that the traces can determine ``n_params`` parameters: at least :data:`MIN_LINES` with a
    ``sensitivity`` (L,) (pixels) of :data:`MIN_LINE_SENSITIVITY_PX`, more points than parameters, and (for a
    fisheye) every point less than 90 degrees off-axis with the focal length ``traces.f0``."""
    raw, starts = traces.raw, traces.starts
    weak = np.nonzero(sensitivity < MIN_LINE_SENSITIVITY_PX)[0]
    if starts.size - weak.size < MIN_LINES:
        raise GeometryError(
            "uninformative_lines",
            f"Lines {weak.tolist()} are too short, or run too close to the image centre, to constrain the "
            "distortion (a line through the centre stays straight under any lens). Trace long features "
            "near the image edges.",
        )
    if raw.shape[0] - 2 * starts.size <= n_params:
        raise GeometryError("too_few_points", "Too few points for the parameters fitted; click more points per line.")
    f0 = traces.f0
    if traces.kind == "fisheye" and not np.all(
        undistort_normalized(traces.kind, np.zeros(4), (raw - traces.centre) / f0)[1]
    ):
        raise GeometryError(
            "bad_fov",
            f"With the focal length {f0:.0f} px some traced points are 90 degrees or more off-axis; give a "
            "larger focal_px or a smaller hfov_deg.",
        )


def _solve_two_stage(
    traces: _Traces, n_params: int, r_max: float, noise_px: float
) -> tuple[FloatArray, FloatArray] | str:
    """Stage 1, the explicit polynomial; stage 2, the OpenCV model started from its conversion.

    Args:
        traces: the traces and parameterisation.
        n_params: P, the number of parameters of stage 2.
        r_max: distance from the principal point to the farthest image corner, pixels.
        noise_px: the soft-L1 loss scale, pixels.

    Returns:
        ``(params (P,), Jacobian (N, P))`` of stage 2, or the solver's message on failure.
    """
    n_rad = traces.n_rad
    solved = _solve(traces.explicit_residuals, np.zeros(n_rad + int(traces.fit_focal)), noise_px)
    if isinstance(solved, str):
        return solved
    x0 = np.zeros(n_params)
    x0[-1] = solved[0][-1] if traces.fit_focal else 0.0
    x0[:n_rad] = explicit_to_opencv(solved[0][:n_rad], r_max / traces.unpack(x0)[0])
    return _solve(traces.opencv_residuals, x0, noise_px)


def _fitted_camera(traces: _Traces, params: FloatArray, r_max: float, image_size: tuple[int, int]) -> CameraModel:
    """The camera of the fitted parameters ``params`` (P,); a :class:`GeometryError` if it cannot undistort every
    traced point or its radial map folds within ``r_max`` pixels of the principal point."""
    kind = traces.kind
    f, coeffs = traces.unpack(params)
    ok = undistort_normalized(kind, coeffs, (traces.raw - traces.centre) / f)[1]
    if not np.all(ok):
        raise GeometryError(
            "not_converged",
            f"The fitted model cannot undistort {int(np.count_nonzero(~ok))} traced points; check that the "
            "traces follow straight features, fit more coefficients (n_radial), or try the other camera model.",
        )
    fold = radial_fold(kind, coeffs, r_max / f)
    if fold is not None:
        raise GeometryError(
            "non_monotonic",
            f"The fitted distortion is not monotonic over the image (it folds about {fold * f:.0f} px from the "
            "principal point), so some pixels would have two undistorted positions. Trace lines nearer the "
            "edges, or fit fewer coefficients (n_radial).",
        )
    centre = traces.centre
    k = np.array([[f, 0.0, centre[0]], [0.0, f, centre[1]], [0.0, 0.0, 1.0]])
    try:
        return CameraModel.create(kind, k, coeffs if kind == "fisheye" or traces.n_rad == 3 else coeffs[:4], image_size)
    except GeometryError as exc:
        raise GeometryError(exc.code, f"The fit produced an invalid camera: {exc.message}") from exc


def _plumb_line_fit(
    traces: _Traces,
    camera: CameraModel,
    solved: tuple[FloatArray, FloatArray],
    names: tuple[str, ...],
    sensitivity: FloatArray,
    r_max: float,
    source: FocalSource,
) -> PlumbLineFit:
    """The :class:`PlumbLineFit` of the fitted ``camera``: residuals before and after (raw pixels), the
    parameters' standard errors from the (N, P) Jacobian in ``solved``, the coverage and the warnings."""
    raw, starts = traces.raw, traces.starts
    params, jac = solved
    f, coeffs = traces.unpack(params)
    before, after = _line_fit(raw, starts)[0], traces.opencv_residuals(params)
    sigma2 = float(np.sum(after**2)) / max(raw.shape[0] - 2 * starts.size - len(names), 1)
    try:
        std = np.sqrt(np.clip(np.diag(np.linalg.inv(jac.T @ jac)) * sigma2, 0.0, None))
    except np.linalg.LinAlgError:
        std = np.full(len(names), np.inf)
    if traces.fit_focal:
        std[-1] *= f  # the parameter is log(f / f0)
    coverage = float(np.max(np.linalg.norm(raw - traces.centre, axis=1))) / r_max
    return PlumbLineFit(
        camera=camera,
        rms_before_px=float(np.sqrt(np.mean(before**2))),
        rms_after_px=float(np.sqrt(np.mean(after**2))),
        line_rms_before_px=_per_line_rms(before, starts),
        line_rms_after_px=_per_line_rms(after, starts),
        line_sensitivity_px=sensitivity,
        parameter_names=names,
        parameter_std=std,
        coverage=coverage,
        focal_source="fitted" if traces.fit_focal else source,
        warnings=_fit_warnings(traces, sensitivity, coverage, f, coeffs, camera.image_size),
    )


def _fit_warnings(
    traces: _Traces,
    sensitivity: FloatArray,
    coverage: float,
    f: float,
    coeffs: FloatArray,
    image_size: tuple[int, int],
) -> tuple[str, ...]:
    """Notes on a usable fit: weak traces (``sensitivity`` (L,) pixels), low ``coverage`` (a fraction of the
    corner radius), and, for a fisheye with focal length ``f`` (pixels) and coefficients ``coeffs`` (4,), image
    corners (of the ``image_size`` (width, height) pixels frame) 90 degrees or more off-axis."""
    weak = np.nonzero(sensitivity < MIN_LINE_SENSITIVITY_PX)[0]
    warnings = [f"Lines {weak.tolist()} hardly constrain the distortion (too short or too central)."] * bool(weak.size)
    if coverage < MIN_COVERAGE:
        warnings.append(
            f"The traces reach only {coverage:.0%} of the way to the image corners; the distortion beyond "
            "is extrapolated. Trace features nearer the corners."
        )
    width, height = image_size
    corners = np.array([[0, 0], [width, 0], [0, height], [width, height]], dtype=np.float64)
    if traces.kind == "fisheye" and not np.all(
        undistort_normalized(traces.kind, coeffs, (corners - traces.centre) / f)[1]
    ):
        warnings.append("The image corners are 90 degrees or more off-axis and cannot be mapped to the ground.")
    return tuple(warnings)
