"""Constant-velocity Kalman filter in the plan, as pure functions on stacks of filters.

State ``x = [x, y, vx, vy]`` (metres, m/s); measurement ``z = [x, y]``. Every function takes
a stack of ``n`` independent filters (``x`` (n, 4), ``P`` (n, 4, 4)) so that one call moves all
tracks of a time step, and returns new arrays. The process noise is the continuous white-noise
acceleration model: per axis, spectral density ``q`` (m^2/s^3),
``Q = q [[dt^3/3, dt^2/2], [dt^2/2, dt]]``.
"""

from __future__ import annotations

from typing import TypeAlias

import numpy as np
import numpy.typing as npt

FloatArray: TypeAlias = npt.NDArray[np.float64]


def transition(dt: FloatArray) -> FloatArray:
    """(n, 4, 4) constant-velocity transition matrices for time steps ``dt`` (n,) seconds."""
    f = np.zeros((dt.shape[0], 4, 4))
    f[:, [0, 1, 2, 3], [0, 1, 2, 3]] = 1.0
    f[:, 0, 2] = dt
    f[:, 1, 3] = dt
    return f


def process_noise(dt: FloatArray, q: FloatArray) -> FloatArray:
    """(n, 4, 4) process noise for steps ``dt`` (n,) s and spectral densities ``q`` (n,) m^2/s^3."""
    out = np.zeros((dt.shape[0], 4, 4))
    a, b, c = q * dt**3 / 3.0, q * dt**2 / 2.0, q * dt
    for i in (0, 1):
        out[:, i, i] = a
        out[:, i, i + 2] = b
        out[:, i + 2, i] = b
        out[:, i + 2, i + 2] = c
    return out


def predict(x: FloatArray, P: FloatArray, dt: FloatArray, q: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Predict ``n`` filters ``dt`` (n,) seconds ahead: ``x' = F x``, ``P' = F P F^T + Q``.

    Args:
        x: (n, 4) states. P: (n, 4, 4) covariances. dt: (n,) seconds (>= 0). q: (n,) m^2/s^3.

    Returns:
        ``(x_pred (n, 4), P_pred (n, 4, 4))``.

    ``F P F^T`` is written out in 2x2 blocks (position ``A``, cross ``B``, velocity ``C``):
    ``A' = A + dt (B + B^T) + dt^2 C``, ``B' = B + dt C``, ``C' = C``; the tracker calls this for
    every track every slot, and the block form is several times faster than two 4x4 products.
    """
    xp = x.copy()
    xp[:, 0] += dt * x[:, 2]
    xp[:, 1] += dt * x[:, 3]
    d = dt[:, None, None]
    a, b, c = P[:, :2, :2], P[:, :2, 2:], P[:, 2:, 2:]
    bt = np.swapaxes(b, 1, 2)
    pp = np.empty_like(P)
    pp[:, :2, :2] = a + d * (b + bt) + d * d * c
    pp[:, :2, 2:] = b + d * c
    pp[:, 2:, :2] = bt + d * c
    pp[:, 2:, 2:] = c
    qa, qb, qc = q * dt**3 / 3.0, q * dt**2 / 2.0, q * dt
    for i in (0, 1):
        pp[:, i, i] += qa
        pp[:, i, i + 2] += qb
        pp[:, i + 2, i] += qb
        pp[:, i + 2, i + 2] += qc
    return xp, pp


def innovation(x: FloatArray, P: FloatArray, z: FloatArray, R: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Innovation ``y = z - Hx`` (n, 2) and its covariance ``S = H P H^T + R`` (n, 2, 2)."""
    return z - x[:, :2], P[:, :2, :2] + R


def inv2(m: FloatArray) -> FloatArray:
    """Inverses of stacked 2x2 matrices (..., 2, 2), in closed form."""
    det = m[..., 0, 0] * m[..., 1, 1] - m[..., 0, 1] * m[..., 1, 0]
    out = np.empty_like(m)
    out[..., 0, 0] = m[..., 1, 1]
    out[..., 1, 1] = m[..., 0, 0]
    out[..., 0, 1] = -m[..., 0, 1]
    out[..., 1, 0] = -m[..., 1, 0]
    out /= det[..., None, None]
    return out


def update(x: FloatArray, P: FloatArray, z: FloatArray, R: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Update ``n`` filters with position measurements.

    Args:
        x: (n, 4) predicted states. P: (n, 4, 4) predicted covariances.
        z: (n, 2) measured positions, metres. R: (n, 2, 2) measurement covariances, m^2.

    Returns:
        ``(x (n, 4), P (n, 4, 4), nis (n,))`` where ``nis`` is the squared Mahalanobis distance
        of the innovation (chi-square with 2 dof for a consistent filter).
    """
    y, s = innovation(x, P, z, R)
    s_inv = inv2(s)
    gain = P[:, :, :2] @ s_inv  # (n, 4, 2)
    xn = x + np.einsum("nij,nj->ni", gain, y)
    # P - K S K^T = P - K H P, symmetrised against round-off.
    pn = P - gain @ P[:, :2, :]
    pn = 0.5 * (pn + np.swapaxes(pn, 1, 2))
    nis = np.einsum("ni,nij,nj->n", y, s_inv, y)
    return xn, pn, nis


def initial_state(z: FloatArray, R: FloatArray, speed_sigma: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Filters started at positions ``z`` (n, 2) with covariance ``R`` (n, 2, 2), at rest, with
    velocity standard deviation ``speed_sigma`` (n,) m/s."""
    n = z.shape[0]
    x = np.zeros((n, 4))
    x[:, :2] = z
    p = np.zeros((n, 4, 4))
    p[:, :2, :2] = R
    p[:, 2, 2] = speed_sigma**2
    p[:, 3, 3] = speed_sigma**2
    return x, p
