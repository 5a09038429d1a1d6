"""Optional compiled kernels (numba) for the fusion and tracking hot spots, and the shim they share.

numba is a pinned dependency (requirements.txt), but every kernel has a numpy reference that gives
the same result (to floating-point round-off) and is used when numba is missing or when the
environment sets ``WORKER_NO_JIT=1``; :data:`AVAILABLE` says which. The tests run both and compare.
Compiled code is cached on disk next to the module (``cache=True``): the first process compiles
(seconds), later ones load it.

Here: :func:`cuboid_boxes`, the image boxes of class-sized cuboids (the inner loop of the vehicle
de-biasing and box refit, :func:`.footprint._predicted_boxes`): the numpy version builds the eight
corners of every cuboid, projects them through the pose and lens, and takes the min/max, with five
(N, 8, ...) temporaries per call; and :func:`solveh_banded_lower`, the banded Cholesky solve of the
track smoother (:func:`..tracking.smooth.smooth_batch`; reference :func:`scipy.linalg.solveh_banded`).
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable
from typing import Any, TypeVar

import numpy as np

from .detections import FloatArray

_numba: Any = None
try:  # pragma: no cover - which branch runs depends on the environment
    if os.environ.get("WORKER_NO_JIT"):
        raise ImportError("disabled by WORKER_NO_JIT")
    import numba

    _numba = numba
except ImportError:  # pragma: no cover
    pass
AVAILABLE = _numba is not None


Function = TypeVar("Function", bound=Callable[..., Any])


def njit(**options: Any) -> Callable[[Function], Function]:
    """``numba.njit(**options)`` when numba is there; otherwise a stand-in that leaves the function plain
    Python (importable; callers check :data:`AVAILABLE` and take their numpy path instead).

    Typed as keeping the function's signature: a compiled function is called like the Python one."""
    if _numba is not None:
        compile_with: Callable[[Function], Function] = _numba.njit(**options)
        return compile_with
    return lambda function: function


@njit(cache=True)
def cuboid_boxes(  # pragma: no cover - compiled
    R: FloatArray,
    c: FloatArray,
    K: FloatArray,
    dist: FloatArray,
    fisheye: bool,
    centre: FloatArray,
    heading: FloatArray,
    dims: FloatArray,
    offset: FloatArray,
) -> FloatArray:
    """(N, 4) boxes ``x1, y1, x2, y2`` (raw pixels) of cuboids standing on the ground, NaN where a
    corner is behind the camera.

    Args:
        R: (3, 3) world-to-camera rotation. c: (3,) camera centre, m. K: (3, 3) intrinsics.
        dist: (5,) ``k1 k2 p1 p2 k3`` (pinhole) or (4,) ``k1..k4`` (fisheye). fisheye: lens model.
        centre: (N, 2) footprint centres, m (``offset`` (2,) m is added first). heading: (N,) rad.
        dims: (N, 3) length, width, height, m.

    Same arithmetic as ``cuboid_corners`` + ``project_points`` + min/max (footprint.py, mapping.py).
    """
    n = centre.shape[0]
    out = np.empty((n, 4))
    along = (0.5, 0.5, -0.5, -0.5)
    across = (0.5, -0.5, -0.5, 0.5)
    k3 = dist[4] if dist.shape[0] > 4 else 0.0
    for i in range(n):
        ch, sh = math.cos(heading[i]), math.sin(heading[i])
        cx, cy = centre[i, 0] + offset[0], centre[i, 1] + offset[1]
        umin = vmin = np.inf
        umax = vmax = -np.inf
        bad = nan_u = nan_v = False
        for corner in range(8):
            q = corner % 4
            al, ac = along[q] * dims[i, 0], across[q] * dims[i, 1]
            px = cx + al * ch + ac * -sh
            py = cy + al * sh + ac * ch
            pz = 0.0 if corner < 4 else dims[i, 2]
            x, y, z = px - c[0], py - c[1], pz - c[2]
            xc = R[0, 0] * x + R[0, 1] * y + R[0, 2] * z
            yc = R[1, 0] * x + R[1, 1] * y + R[1, 2] * z
            zc = R[2, 0] * x + R[2, 1] * y + R[2, 2] * z
            if not zc > 1e-6:
                bad = True
                break
            a, b = xc / zc, yc / zc
            if fisheye:
                rr = math.sqrt(a * a + b * b)
                th = math.atan(rr)
                t2 = th * th
                thd = th * (1.0 + t2 * (dist[0] + t2 * (dist[1] + t2 * (dist[2] + t2 * dist[3]))))
                scale = thd / rr if rr > 1e-12 else 1.0
                xd, yd = a * scale, b * scale
            else:
                r2 = a * a + b * b
                radial = 1.0 + r2 * (dist[0] + r2 * (dist[1] + r2 * k3))
                xd = a * radial + 2.0 * dist[2] * a * b + dist[3] * (r2 + 2.0 * a * a)
                yd = b * radial + dist[2] * (r2 + 2.0 * b * b) + 2.0 * dist[3] * a * b
            u = K[0, 0] * xd + K[0, 1] * yd + K[0, 2]
            v = K[1, 1] * yd + K[1, 2]
            nan_u |= u != u
            nan_v |= v != v
            umin, umax = min(umin, u), max(umax, u)
            vmin, vmax = min(vmin, v), max(vmax, v)
        if bad:
            nan_u = nan_v = True
        out[i, 0], out[i, 2] = (np.nan, np.nan) if nan_u else (umin, umax)
        out[i, 1], out[i, 3] = (np.nan, np.nan) if nan_v else (vmin, vmax)
    return out


@njit(cache=True)
def solveh_banded_lower(ab: FloatArray, b: FloatArray) -> FloatArray:  # pragma: no cover - compiled
    """Solve ``A x = b`` for symmetric positive definite banded ``A`` in lower form
    (``ab[i, j] = A[j + i, j]``, (kd + 1, N)); ``b`` (N,). The same as
    ``scipy.linalg.solveh_banded(ab, b, lower=True)`` (Cholesky ``L L^T``, column by column),
    without LAPACK's per-column call overhead, which dominates for the smoother's narrow band.
    Raises ``ValueError`` if ``A`` is not positive definite."""
    kd = ab.shape[0] - 1
    n = ab.shape[1]
    L = np.ascontiguousarray(ab.T)  # (N, kd + 1): one column's band is contiguous
    x = b.copy()
    for j in range(n):
        ajj = L[j, 0]
        if not ajj > 0.0:
            raise ValueError("matrix is not positive definite")
        ajj = np.sqrt(ajj)
        L[j, 0] = ajj
        kn = min(kd, n - 1 - j)
        for p in range(1, kn + 1):
            L[j, p] /= ajj
        for c in range(1, kn + 1):
            vc = L[j, c]
            for r in range(c, kn + 1):
                L[j + c, r - c] -= L[j, r] * vc
    for j in range(n):
        x[j] /= L[j, 0]
        xj = x[j]
        for p in range(1, min(kd, n - 1 - j) + 1):
            x[j + p] -= L[j, p] * xj
    for j in range(n - 1, -1, -1):
        s = x[j]
        for p in range(1, min(kd, n - 1 - j) + 1):
            s -= L[j, p] * x[j + p]
        x[j] = s / L[j, 0]
    return x
