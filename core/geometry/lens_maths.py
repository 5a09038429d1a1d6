"""The lens maths of the plumb-line fit (:mod:`.plumb_line`), on normalised image coordinates.

The OpenCV models (pinhole ``k1 k2 p1 p2 [k3]``, fisheye ``k1..k4``) inverted by Newton's method
(:func:`undistort_normalized`), the explicit undistortion polynomial of the fit's first stage
(:func:`undistort_explicit`), its conversion to OpenCV coefficients (:func:`explicit_to_opencv`),
and where a radial map stops increasing (:func:`radial_fold`). Each inversion also gives the
magnifications the fit divides its residuals by.
"""

from __future__ import annotations

import numpy as np

from .camera import BoolArray, CameraKind, FloatArray

#: (undistorted (N, 2), valid (N,), radial magnification (N,), tangential magnification (N,))
LensOutput = tuple[FloatArray, BoolArray, FloatArray, FloatArray]

_NEWTON_ITERATIONS = 40
_MAX_THETA = 0.5 * np.pi - 1e-6


def fisheye_poly(k: FloatArray, theta: FloatArray) -> tuple[FloatArray, FloatArray]:
    """theta_d(theta) and its derivative for the OpenCV fisheye model, (N,) each."""
    t2 = theta * theta
    poly = 1.0 + t2 * (k[0] + t2 * (k[1] + t2 * (k[2] + t2 * k[3])))
    dpoly = 1.0 + t2 * (3 * k[0] + t2 * (5 * k[1] + t2 * (7 * k[2] + t2 * 9 * k[3])))
    return theta * poly, dpoly


def pinhole_map(d: FloatArray, x: FloatArray, y: FloatArray) -> tuple[FloatArray, ...]:
    """Distorted (xd, yd), its Jacobian entries (a, b; b, c) and d r_d / d r_u, all (N,)."""
    k1, k2, p1, p2, k3 = d
    r2 = x * x + y * y
    rad = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3))
    drad = k1 + r2 * (2 * k2 + 3 * k3 * r2)
    xd = x * rad + 2 * p1 * x * y + p2 * (r2 + 2 * x * x)
    yd = y * rad + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y
    a = rad + 2 * x * x * drad + 2 * p1 * y + 6 * p2 * x
    b = 2 * x * y * drad + 2 * p1 * x + 2 * p2 * y
    c = rad + 2 * y * y * drad + 6 * p1 * y + 2 * p2 * x
    return xd, yd, a, b, c, rad + 2 * r2 * drad


def undistort_normalized(kind: CameraKind, dist: FloatArray, xd: FloatArray) -> LensOutput:
    """Invert the OpenCV model by Newton on normalised distorted points ``xd`` (N, 2).

    Invalid points: Newton did not converge, the radial map is decreasing there (past a fold)
    or, for a fisheye, 90 degrees or more off-axis. Magnifications: ``m_r = d r_u / d r_d`` and
    ``m_t = r_u / r_d`` (radial terms only; p1 p2 are small).
    """
    r_d = np.hypot(xd[:, 0], xd[:, 1])
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        if kind == "fisheye":
            theta = np.minimum(r_d, _MAX_THETA)
            for _ in range(_NEWTON_ITERATIONS):
                value, slope = fisheye_poly(dist, theta)
                theta = np.clip(theta - (value - r_d) / slope, 0.0, _MAX_THETA)
            value, slope = fisheye_poly(dist, theta)
            m_t = np.where(r_d > 0, np.tan(theta) / np.where(r_d > 0, r_d, 1.0), 1.0)
            ok = (np.abs(value - r_d) < 1e-9) & (slope > 0) & (theta < _MAX_THETA) & np.isfinite(m_t)
            return xd * m_t[:, None], ok, 1.0 / (np.cos(theta) ** 2 * slope), m_t
        d = np.zeros(5)
        d[: dist.size] = dist
        x, y = xd[:, 0].copy(), xd[:, 1].copy()
        for _ in range(_NEWTON_ITERATIONS):
            fx, fy, a, b, c, _ = pinhole_map(d, x, y)
            fx, fy, det = fx - xd[:, 0], fy - xd[:, 1], a * c - b * b
            x, y = x - (c * fx - b * fy) / det, y - (a * fy - b * fx) / det
        fx, fy, _, _, _, slope = pinhole_map(d, x, y)
        ok = (np.hypot(fx - xd[:, 0], fy - xd[:, 1]) < 1e-9) & (slope > 0) & np.isfinite(x) & np.isfinite(y)
        m_t = np.where(r_d > 0, np.hypot(x, y) / np.where(r_d > 0, r_d, 1.0), 1.0)
        return np.stack([x, y], axis=1), ok, 1.0 / slope, m_t


def undistort_explicit(kind: CameraKind, a: FloatArray, xd: FloatArray) -> LensOutput:
    """Explicit undistortion polynomial on normalised points ``xd`` (N, 2), stage 1 of the fit.

    Pinhole ``r_u = r_d (1 + a1 r_d^2 + ...)``; fisheye ``theta = r_d (1 + a1 r_d^2 + ...)``.
    """
    r_d = np.hypot(xd[:, 0], xd[:, 1])
    powers = r_d[:, None] ** (2 * np.arange(1, a.size + 1))
    scale = 1.0 + powers @ a
    slope = 1.0 + powers @ (a * (2 * np.arange(1, a.size + 1) + 1))
    if kind == "pinhole":
        return xd * scale[:, None], slope > 0, slope, scale
    theta = r_d * scale
    ok = (slope > 0) & (theta >= 0) & (theta < _MAX_THETA)
    theta = np.clip(theta, 0.0, _MAX_THETA)
    m_t = np.where(r_d > 0, np.tan(theta) / np.where(r_d > 0, r_d, 1.0), 1.0)
    return xd * m_t[:, None], ok, slope / np.cos(theta) ** 2, m_t


def explicit_to_opencv(a: FloatArray, rd_max: float) -> FloatArray:
    """OpenCV radial coefficients (n,) fitted by linear least squares to the explicit map.

    Pinhole: ``r_d / r_u - 1 = sum k_i r_u^(2i)``; fisheye the same with ``theta`` for ``r_u``.
    """
    r_d = np.linspace(0.0, rd_max, 201)[1:]
    r_u = r_d * (1.0 + (r_d[:, None] ** (2 * np.arange(1, a.size + 1))) @ a)
    design = r_u[:, None] ** (2 * np.arange(1, a.size + 1))
    return np.asarray(np.linalg.lstsq(design, r_d / r_u - 1.0, rcond=None)[0], dtype=np.float64)


def radial_fold(kind: CameraKind, dist: FloatArray, rd_max: float) -> float | None:
    """Normalised distorted radius where the radial map stops increasing before ``rd_max``.

    ``None`` if it increases until it reaches ``rd_max`` (a pinhole must get there within
    undistorted radius 20, i.e. 87 degrees off-axis; a fisheye within 180 degrees).
    """
    if kind == "fisheye":
        rd = fisheye_poly(dist, np.linspace(0.0, np.pi, 20001))[0]
    else:
        r = np.linspace(0.0, 20.0, 40001)
        k3 = dist[4] if dist.size > 4 else 0.0
        rd = r * (1.0 + r * r * (dist[0] + r * r * (dist[1] + r * r * k3)))
    reach = np.nonzero(rd >= rd_max)[0]
    falling = np.nonzero(np.diff(rd[: (int(reach[0]) if reach.size else rd.size - 1) + 1]) <= 0)[0]
    if falling.size:
        return float(rd[falling[0]])
    return None if reach.size else float(rd.max())
