"""One hour of synthetic intersection trajectories (about 30 road users present, 15 Hz) -> conflicts.

The scene: a signalised four-leg intersection, two lanes per direction (3.5 m), a 60 s cycle
(east–west green 0–27 s, north–south green 30–57 s), vehicles arriving at random on every
approach (through, left from the inner lane, right from the outer lane; 3 % buses), queues that
form on red and discharge on green, cyclists in kerbside bike lanes, and pedestrians who wait for
their walk phase on the four crosswalks (8 % cross against it). Nobody yields, so turning
vehicles and crossing pedestrians produce real conflicts, and queues produce many stopped pairs.
Positions carry 3 cm of tracker noise; velocities are the (smooth) analytic ones, as a tracker's
smoother would give.

Timed on one core (the process pins itself to one CPU; pandas' CSV reader threads and any BLAS
threads then share it), best of ``--repeat``: reading the CSV (with validation), and
``find_conflicts``.

    OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 .venv/bin/python bench/conflict_measures.py [--hours 1]
        [--repeat 3] [--seed 1] [--keep DIR]

``find_conflicts`` is timed with the default straight-line prediction and along the site's movements
(``prediction="movement"``), in the same run; the movements (which type the conflicts in both) are learned
once and timed on their own.
"""

from __future__ import annotations

import argparse
import itertools
import os
import sys
import tempfile
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import TypeVar

import numpy as np
import pandas as pd

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
from core.measures import (
    ConflictSettings,
    find_conflicts,
    read_trajectories,
    summarize,
    trajectories_from_frame,
    write_conflicts,
    write_summary,
    write_trajectories,
)
from core.measures.movements import learn_movements

T = TypeVar("T")
HZ = 15.0
DT = 1.0 / HZ
CYCLE, GREEN = 60.0, 27.0  # EW green [0, 27), NS green [30, 57)
LANE = 3.5
APPROACH = 100.0  # metres of approach before the centre
STOP_LINE = 16.0  # distance of the stop line from the centre
CROSSWALK = 13.5  # crosswalk centre line distance from the centre
DECEL, ACCEL = 2.5, 2.0
NOISE_M = 0.03


@dataclass
class Path2D:
    """A centre line: (n, 2) points and their cumulative arclength (n,)."""

    pts: np.ndarray
    s: np.ndarray

    @classmethod
    def of(cls, pts: np.ndarray) -> Path2D:
        return cls(pts, np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(pts, axis=0).T))]))

    def at(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Position (m) and heading (rad) at arclengths ``s``."""
        x = np.interp(s, self.s, self.pts[:, 0])
        y = np.interp(s, self.s, self.pts[:, 1])
        seg = np.diff(self.pts, axis=0)
        h = np.unwrap(np.arctan2(seg[:, 1], seg[:, 0]))
        mid = (self.s[1:] + self.s[:-1]) / 2
        return x, y, np.interp(s, mid, h)


def rotate(pts: np.ndarray, quarter: int) -> np.ndarray:
    a = quarter * np.pi / 2
    c, s = np.cos(a), np.sin(a)
    return pts @ np.array([[c, s], [-s, c]])


def arc(cx: float, cy: float, r: float, a0: float, a1: float, n: int = 24) -> np.ndarray:
    a = np.linspace(a0, a1, n)
    return np.column_stack([cx + r * np.cos(a), cy + r * np.sin(a)])


def eb_paths() -> dict[str, Path2D]:
    """Eastbound movements (the others are rotations): centre lines from 100 m out to 100 m out."""
    inner, outer, bike = -LANE / 2, -1.5 * LANE, -2 * LANE - 0.75
    far = APPROACH
    return {
        "through_inner": Path2D.of(np.array([[-far, inner], [far, inner]])),
        "through_outer": Path2D.of(np.array([[-far, outer], [far, outer]])),
        "right": Path2D.of(np.vstack([[[-far, outer]], arc(-10, -10, 10 + outer, np.pi / 2, 0), [[-outer, -far]]])),
        "left": Path2D.of(np.vstack([[[-far, inner]], arc(-10, 10, 10 - inner, -np.pi / 2, 0), [[-inner, far]]])),
        "bike": Path2D.of(np.array([[-far, bike], [far, bike]])),
    }


def green_window(quarter: int, t: float) -> tuple[float, float]:
    """The green window ``[start, end)`` of approach ``quarter`` containing ``t`` or the next one."""
    offset = 0.0 if quarter % 2 == 0 else CYCLE / 2
    k = np.floor((t - offset) / CYCLE)
    for start in (offset + k * CYCLE, offset + (k + 1) * CYCLE):
        if t < start + GREEN:
            return float(start), float(start + GREEN)
    raise AssertionError


def profile(t: np.ndarray, t_arr: float, v0: float, s_q: float | None, t_dep: float) -> tuple[np.ndarray, ...]:
    """Arclength, speed and acceleration of cruise -> stop at ``s_q`` -> wait -> go (or cruise)."""
    tau = t - t_arr
    if s_q is None:
        return v0 * tau, np.full_like(t, v0), np.zeros_like(t)
    d = max(DECEL, v0 * v0 / (2 * max(s_q, 1.0)))
    s_brake = v0 * v0 / (2 * d)
    t_d0 = max(0.0, (s_q - s_brake) / v0)
    t_stop = t_d0 + v0 / d
    g = t - t_arr - (t_dep - t_arr)  # time since departure
    s = np.where(tau < t_d0, v0 * tau, 0.0)
    v = np.where(tau < t_d0, v0, 0.0)
    a = np.zeros_like(t)
    m = (tau >= t_d0) & (tau < t_stop)
    u = tau - t_d0
    s = np.where(m, v0 * t_d0 + v0 * u - d * u * u / 2, s)
    v = np.where(m, v0 - d * u, v)
    a = np.where(m, -d, a)
    m = (tau >= t_stop) & (g < 0)
    s = np.where(m, s_q, s)
    t_acc = v0 / ACCEL
    m = (g >= 0) & (g < t_acc)
    s = np.where(m, s_q + ACCEL * g * g / 2, s)
    v = np.where(m, ACCEL * g, v)
    a = np.where(m, ACCEL, a)
    m = g >= t_acc
    s = np.where(m, s_q + ACCEL * t_acc * t_acc / 2 + v0 * (g - t_acc), s)
    v = np.where(m, v0, v)
    return s, v, a


#: One synthetic track before it is cut to the study and the approach: ``(class, path, quarter, t (n,) s,
#: arclength (n,) m, speed (n,) m/s, acceleration (n,) m/s², length m, width m)``.
Track = tuple[str, Path2D, int, np.ndarray, np.ndarray, np.ndarray, np.ndarray, float, float]


def generate(hours: float, seed: int) -> pd.DataFrame:
    """The synthetic trajectories table (the trajectories file's columns).

    The tracks are drawn lazily (:func:`vehicle_tracks`, :func:`pedestrian_tracks`) and each is put in the
    table (:func:`track_frame`, which draws its position noise) before the next is drawn, so one seed gives
    one table.
    """
    rng = np.random.default_rng(seed)
    duration = hours * 3600.0
    paths = eb_paths()
    out: list[pd.DataFrame] = []
    for track in itertools.chain(vehicle_tracks(rng, paths, duration), pedestrian_tracks(rng, duration)):
        frame = track_frame(rng, len(out) + 1, track, duration)
        if frame is not None:
            out.append(frame)
    return pd.concat(out, ignore_index=True)


def track_frame(rng: np.random.Generator, track_id: int, track: Track, duration: float) -> pd.DataFrame | None:
    """The rows of one track inside its path and the study ``[0, duration)`` s, rotated to its approach, with
    3 cm of position noise; None when fewer than 2 rows are left."""
    kind, path, quarter, t, s, v, a, length, width = track
    keep = (s >= 0) & (s <= path.s[-1]) & (t >= 0) & (t < duration)
    if keep.sum() < 2:
        return None
    t, s, v, a = t[keep], s[keep], v[keep], a[keep]
    x, y, h = path.at(s)
    pts = rotate(np.column_stack([x, y]), quarter) + rng.normal(0, NOISE_M, (len(t), 2))
    h = h + quarter * np.pi / 2
    return pd.DataFrame(
        {
            "track_id": track_id,
            "class": kind,
            "t": t,
            "frame": np.rint(t * HZ).astype(int),
            "x": pts[:, 0],
            "y": pts[:, 1],
            "vx": v * np.cos(h),
            "vy": v * np.sin(h),
            "speed": v,
            "accel": a,
            "heading_deg": np.degrees(np.arctan2(np.sin(h), np.cos(h))),
            "length": length,
            "width": width,
        }
    )


def vehicle_tracks(rng: np.random.Generator, paths: dict[str, Path2D], duration: float) -> Iterator[Track]:
    """Every vehicle and cyclist of the ``duration`` s, approach by approach, lane by lane."""
    for quarter in range(4):
        for lane, arrivals in lane_arrivals(rng, duration).items():
            yield from lane_tracks(rng, paths, quarter, lane, arrivals)


def lane_arrivals(rng: np.random.Generator, duration: float) -> dict[str, list[float]]:
    """Poisson arrival times (s) in each lane of one approach, at least 2 s apart."""
    lanes: dict[str, list[float]] = {"inner": [], "outer": [], "bike": []}
    for lane, rate in (("inner", 0.06), ("outer", 0.06), ("bike", 0.01)):
        t_arr = np.cumsum(rng.exponential(1.0 / rate, int(duration * rate * 1.3) + 10))
        t_arr = t_arr[t_arr < duration]
        # At least 2 s between entries: t'_k = max(t_k, t'_(k-1) + 2) = 2k + max_(j<=k)(t_j - 2j).
        k = np.arange(len(t_arr))
        t_arr = np.maximum.accumulate(t_arr - 2.0 * k) + 2.0 * k
        t_arr = t_arr[t_arr < duration]
        lanes[lane] = list(t_arr)
    return lanes


def lane_tracks(
    rng: np.random.Generator, paths: dict[str, Path2D], quarter: int, lane: str, arrivals: list[float]
) -> Iterator[Track]:
    """The vehicles arriving at times ``arrivals`` (s) in ``lane`` of approach ``quarter``: through the green,
    or queued at the stop line (behind the vehicles already waiting) and discharged 1.5 s apart."""
    stop_s = APPROACH - STOP_LINE
    queue_green, queue_len, queue_n, clear = -1.0, 0.0, 0, -1e9
    for t0 in arrivals:
        if lane == "bike":
            kind, length, width, v0, path = "bicycle", 1.8, 0.6, rng.uniform(4, 6), paths["bike"]
        else:
            bus = rng.random() < 0.03
            kind, length, width = ("bus", 12.0, 2.55) if bus else ("car", 4.5, 1.8)
            v0 = rng.uniform(10, 13)
            turn = rng.random()
            name = ("left" if lane == "inner" else "right") if turn < 0.25 else f"through_{lane}"
            path = paths[name]
        s_stop = stop_s - length / 2
        t_reach = t0 + s_stop / v0
        g0, g1 = green_window(quarter, t_reach)
        if g0 <= t_reach <= g1 - 2.0 and t_reach >= clear:
            s_q, t_dep = None, 0.0
            clear = t_reach + 2.0
        else:
            if g0 != queue_green:
                queue_green, queue_len, queue_n = g0, 0.0, 0
            s_q = s_stop - queue_len
            queue_len += length + 3.0
            t_stop_est = t0 + s_q / v0 + v0 / (2 * DECEL)
            t_dep = max(g0 + 1.0 + 1.5 * queue_n, t_stop_est + 1.0)
            queue_n += 1
            clear = t_dep + np.sqrt(2 * max(s_stop - s_q, 0.1) / ACCEL) + 2.0
        t_end = t0 + (path.s[-1] + 60.0) / v0 + (0 if s_q is None else t_dep - t0)
        t = np.arange(np.ceil(t0 * HZ), np.floor(t_end * HZ)) / HZ
        s, v, a = profile(t, t0, v0, s_q, t_dep)
        yield kind, path, quarter, t, s, v, a, length, width


def pedestrian_tracks(rng: np.random.Generator, duration: float) -> Iterator[Track]:
    """Pedestrians on each leg's crosswalk, both directions; they walk with the parallel green (8 % against
    it), else wait at the kerb for it."""
    for quarter in range(4):
        for direction in (1, -1):
            rate = 0.043
            walkers = np.cumsum(rng.exponential(1.0 / rate, int(duration * rate * 1.3) + 10))
            for t0 in walkers[walkers < duration]:
                yield one_pedestrian(rng, quarter, direction, t0)


def one_pedestrian(rng: np.random.Generator, quarter: int, direction: int, t0: float) -> Track:
    """One pedestrian reaching the crosswalk of leg ``quarter`` (walking north if ``direction`` is 1) 13 m
    after ``t0`` (s), at 1.1-1.7 m/s."""
    v0 = rng.uniform(1.1, 1.7)
    ys = np.array([-22.0, -9.0, 9.0, 22.0]) * direction
    pts = np.column_stack([np.full(4, -CROSSWALK), ys])
    path = Path2D.of(pts)
    t_curb = t0 + 13.0 / v0
    walk0, walk1 = green_window(quarter + 1, t_curb)  # parallel to the crossing direction
    walk1 -= 7.0
    if rng.random() < 0.08 or walk0 <= t_curb <= walk1 - 4.0:
        s_q, t_dep = None, 0.0
    else:
        s_q = 13.0
        t_dep = max(walk0 + rng.uniform(0, 3), t_curb)
    t_end = t0 + 44.0 / v0 + (0 if s_q is None else t_dep - t_curb)
    t = np.arange(np.ceil(t0 * HZ), np.floor(t_end * HZ)) / HZ
    if s_q is None:
        s, v, a = profile(t, t0, v0, None, 0.0)
    else:
        s = np.where(t < t_curb, v0 * (t - t0), np.where(t < t_dep, s_q, s_q + v0 * (t - t_dep)))
        v = np.where((t >= t_curb) & (t < t_dep), 0.0, v0)
        a = np.zeros_like(t)
    return "person", path, quarter, t, s, v, a, 0.6, 0.6


def best_of(repeat: int, func: Callable[[], T]) -> tuple[float, T]:
    """The shortest of ``repeat`` timed runs, and the result of the last."""
    times: list[float] = []
    for _ in range(repeat):
        start = time.perf_counter()
        result = func()
        times.append(time.perf_counter() - start)
    return min(times), result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--hours", type=float, default=1.0)
    parser.add_argument("--repeat", type=int, default=3, choices=range(1, 100), metavar="N")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--keep", type=Path, help="write the synthetic trajectories and conflicts here")
    args = parser.parse_args()
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})

    df = generate(args.hours, args.seed)
    present = df.groupby("frame").size()
    folder = args.keep or Path(tempfile.mkdtemp(prefix="bench-conflicts-"))
    folder.mkdir(parents=True, exist_ok=True)
    csv = folder / "trajectories.csv"
    write_trajectories(trajectories_from_frame(df), csv)
    read_s, traj = best_of(args.repeat, lambda: read_trajectories(csv))
    # The movements are learned once (find_conflicts learns them itself when not given); both predictions are
    # timed in the same run, so that their ratio is fair on a shared machine.
    learn_s, movements = best_of(args.repeat, lambda: learn_movements(traj))
    find_s, table = best_of(args.repeat, lambda: find_conflicts(traj, movements=movements))
    along_s, along = best_of(
        args.repeat, lambda: find_conflicts(traj, movements=movements, settings=ConflictSettings(prediction="movement"))
    )
    counts = table.conflicts.groupby(["conflict_type", "severity"]).size()
    print(
        f"synthetic: {args.hours:g} h, {len(df):,} rows, {df['track_id'].nunique():,} tracks, "
        f"road users present: mean {present.mean():.1f}, max {present.max()} ({HZ:g} Hz)"
    )
    print(
        f"interactions: {len(table.interactions):,}; candidates (min TTC <= {table.settings.candidate_ttc_s} s): "
        f"{len(table.indicators):,}; conflicts: {len(table.conflicts):,}"
    )
    print(counts.to_string())
    print(
        f"movements learned: {len(movements.paths)} ({', '.join(p.name for p in movements.paths)}); "
        f"{int((movements.track_path >= 0).sum()):,} of {int((traj.track_category != 0).sum()):,} vehicle and "
        f"cyclist tracks on one; prediction along them: {len(along.conflicts):,} conflicts"
    )
    print(
        f"read + validate CSV: {read_s:.2f} s; learn movements: {learn_s:.2f} s; find_conflicts (straight "
        f"lines, the default): {find_s:.2f} s; along the movements: {along_s:.2f} s (ratio {along_s / find_s:.2f}); "
        f"total, default: {read_s + learn_s + find_s:.2f} s (one core, best of {args.repeat})"
    )
    if args.keep:
        write_conflicts(table.conflicts, folder / "conflicts.csv")
        write_summary(summarize(table.conflicts, start=None, span_s=table.span_s), folder / "summary.csv")


if __name__ == "__main__":
    main()
