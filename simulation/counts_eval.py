"""Counts found against true counts: :mod:`core.measures.counts` scored on a generated scene.

The *true* counts are :func:`core.measures.counts.count_study` on the scene's true trajectories
(``Scene.truth``) with each true vehicle on the simulation lane path it drove (:func:`true_movements`: the
one of the 16 paths of :func:`.layout.vehicle_path` its every position lies on, within 5 cm; a vehicle seen
only where its lane's paths still coincide has no known movement and is left out of the accuracy). The
*found* counts are the same function on the trajectories the production pipeline
(:func:`core.tracking.pipeline.run`) makes from the scene's detections, with the movements learned from
those trajectories (:func:`core.measures.learn_movements`, as the analysis and ``manage.py counts`` do).
Pedestrian crossings are :mod:`core.measures.crosswalks`' on both sides (on the truth, from exact positions).

Reported (:class:`CountsReport`):

* **movement assignment accuracy**: of the counted vehicle and cyclist tracks matched to a true vehicle with a
  known movement (CLEAR-MOT matching, :func:`.conflict_eval.track_identities`; a track's true vehicle is the one
  it is matched to most often), the share whose approach and movement are the true vehicle's (an unassigned
  track counts as wrong); and, of the true vehicles counted, the share counted exactly once with the right
  movement (misses and double counts are wrong);
* **counts per interval × approach × movement** (vehicles and cyclists, all classes together), true against
  found, within the target ``|found - true| <= max(5 % of true, 2)``;
* **pedestrian crossings per crosswalk × direction**, true against found, within 5 %.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd
from scipy.spatial import cKDTree

from core.measures import SiteMovements, Trajectories, learn_movements, trajectories_from_frame, zones_from_site
from core.measures.counts import DEFAULT_INTERVAL_S, Counts, count_study
from core.measures.movements import MovementPath

from .agents import lane_paths
from .conflict_eval import track_identities

#: A true position within this distance (m) of a lane path lies on it.
ON_PATH_M = 0.05
APPROACH_NAMES = ("EB", "NB", "WB", "SB")
TURN_NAMES = {"straight": "through", "left": "left", "right": "right"}
#: The count targets (issue 18): vehicles within max(5 %, 2) per cell, pedestrians within 5 %.
SHARE_TOLERANCE = 0.05
VEHICLE_TOLERANCE = 2


def simulation_paths() -> tuple[MovementPath, ...]:
    """The 16 lane paths of the simulation as movement paths (labels ``"EB left"``, … as the zones name them)."""
    out = []
    for (approach, lane, move), path in sorted(lane_paths().items()):
        points = path.points[np.concatenate([[True], np.hypot(*np.diff(path.points, axis=0).T) > 1e-9])]
        label = f"{APPROACH_NAMES[approach]} {TURN_NAMES[move]}"
        out.append(MovementPath(f"{label}, lane {lane + 1}", label, points, 3.5, 0))
    return tuple(out)


def true_movements(traj: Trajectories) -> SiteMovements:
    """Each true vehicle or cyclist on the simulation path it drove (-1: pedestrians, and vehicles seen only
    where the paths of their lane coincide)."""
    paths = simulation_paths()
    trees = [cKDTree(p.centreline) for p in paths]
    track_of = np.full(traj.n_tracks, -1, np.int64)
    for k in range(traj.n_tracks):
        if str(traj.track_class[k]) == "person":
            continue
        r = traj.rows(k)
        xy = np.column_stack([traj.x[r], traj.y[r]])
        # The paths are sampled 0.25 m apart: a point on one is within 0.125 m of a sample, and the
        # distance to the polyline is what counts; a KD-tree query to the samples bounds it well enough.
        fits = [i for i, tree in enumerate(trees) if float(tree.query(xy)[0].max()) <= 0.125 + ON_PATH_M]
        if len(fits) == 1:
            track_of[k] = fits[0]
    return SiteMovements(paths, track_of)


@dataclass(frozen=True)
class CountsReport:
    """The scores (see the module docstring).

    Attributes:
        n_matched: counted tracks matched to a true vehicle of known movement; n_right: those with its movement.
        n_true: true vehicles of known movement counted; n_once_right: those counted once, rightly.
        cells: per interval × approach × movement: ``true``, ``found``, ``ok``.
        crossings: per crosswalk × direction: ``true``, ``found``, ``ok``.
        truth, found: the two :class:`Counts`.
    """

    n_matched: int
    n_right: int
    n_true: int
    n_once_right: int
    cells: pd.DataFrame
    crossings: pd.DataFrame
    truth: Counts
    found: Counts

    @property
    def accuracy(self) -> float:
        return self.n_right / self.n_matched if self.n_matched else float("nan")

    @property
    def true_accuracy(self) -> float:
        return self.n_once_right / self.n_true if self.n_true else float("nan")

    def _by(self, how: str) -> int:
        users = self.found.users
        return int(((users["kind"] != "pedestrian") & (users["assigned_by"] == how)).sum())

    def markdown(self) -> str:
        lines = [
            "| measure | value | target |",
            "|---|---|---|",
            f"| movement assignment accuracy (counted tracks) | {self.accuracy:.3f} ({self.n_right}/{self.n_matched}) "
            "| >= 0.95 |",
            f"| true vehicles counted once with their movement | {self.true_accuracy:.3f} "
            f"({self.n_once_right}/{self.n_true}) | |",
            f"| cells within max(5 %, 2 vehicles) | {int(self.cells['ok'].sum())}/{len(self.cells)} | all |",
            f"| crosswalk × direction within 5 % | {int(self.crossings['ok'].sum())}/{len(self.crossings)} | all |",
            f"| unassigned share, vehicles (true / found) | {self.truth.unassigned_share('vehicle'):.3f} / "
            f"{self.found.unassigned_share('vehicle'):.3f} | |",
            f"| found vehicles on a movement path / by their own turn | {self._by('path')} / {self._by('turn')} | |",
            f"| vehicle tracks that did not enter (true / found) | {self.truth.not_entered} / {self.found.not_entered} "
            "| |",
            "",
            "| interval start (s) | approach | movement | true | found | ok |",
            "|---:|---|---|---:|---:|---|",
        ]
        for r in self.cells.itertuples(index=False):
            ok = "yes" if r.ok else "NO"
            lines.append(f"| {r.interval_start:g} | {r.approach} | {r.movement} | {r.true} | {r.found} | {ok} |")
        lines += ["", "| crosswalk:direction | true | found | ok |", "|---|---:|---:|---|"]
        for r in self.crossings.itertuples(index=False):
            lines.append(f"| {r.movement} | {r.true} | {r.found} | {'yes' if r.ok else 'NO'} |")
        return "\n".join(lines)


def _side_by_side(truth: pd.DataFrame, found: pd.DataFrame, keys: list[str]) -> pd.DataFrame:
    a = truth.groupby(keys)["count"].sum().rename("true")
    b = found.groupby(keys)["count"].sum().rename("found")
    both = pd.concat([a, b], axis=1).fillna(0).astype(np.int64).reset_index()
    return both[(both["true"] > 0) | (both["found"] > 0)].reset_index(drop=True)


def evaluate_counts(
    truth: pd.DataFrame, trajectories: pd.DataFrame, site: dict[str, Any], *, interval_s: float = DEFAULT_INTERVAL_S
) -> CountsReport:
    """Score the counts of the tracked ``trajectories`` against the ``truth``'s (module docstring)."""
    zones = zones_from_site(site)
    true_traj = trajectories_from_frame(truth)
    tracked = trajectories.assign(heading_deg=trajectories["heading_deg"].fillna(0.0))  # as `analyze` does
    found_traj = trajectories_from_frame(tracked)
    span = (float(true_traj.t.min()), float(true_traj.t.max()) + true_traj.dt)
    true_counts = count_study(true_traj, zones, true_movements(true_traj), interval_s=interval_s, span=span)
    found_counts = count_study(found_traj, zones, learn_movements(found_traj, zones), interval_s=interval_s, span=span)

    tv, fv = (c.users[c.users["kind"] != "pedestrian"] for c in (true_counts, found_counts))
    known = tv[tv["movement"] != "unassigned"].set_index("track_id")[["approach", "movement"]]
    ident = track_identities(truth, tracked)
    true_of = ident.groupby("track_id")["true_id"].agg(lambda s: int(s.mode().iloc[0]))
    fv = fv.assign(true_id=fv["track_id"].map(true_of))
    matched = fv[fv["true_id"].isin(known.index)]
    right = (
        matched["approach"].to_numpy() == known.loc[matched["true_id"], "approach"].to_numpy()
    ) & (matched["movement"].to_numpy() == known.loc[matched["true_id"], "movement"].to_numpy())  # fmt: skip
    per_true = matched.assign(right=right).groupby("true_id")["right"].agg(["size", "all"])
    once_right = int(((per_true["size"] == 1) & per_true["all"]).sum())

    veh_t, veh_f = (c.table[~c.table["movement"].str.startswith("crosswalk:")] for c in (true_counts, found_counts))
    cells = _side_by_side(veh_t, veh_f, ["interval_start", "approach", "movement"])
    allowed = np.maximum(SHARE_TOLERANCE * cells["true"], VEHICLE_TOLERANCE)
    cells["ok"] = (cells["found"] - cells["true"]).abs() <= allowed
    ped_t, ped_f = (c.table[c.table["movement"].str.startswith("crosswalk:")] for c in (true_counts, found_counts))
    crossings = _side_by_side(ped_t, ped_f, ["movement"])
    crossings["ok"] = (crossings["found"] - crossings["true"]).abs() <= SHARE_TOLERANCE * crossings["true"]
    return CountsReport(
        n_matched=len(matched),
        n_right=int(right.sum()),
        n_true=len(known),
        n_once_right=once_right,
        cells=cells,
        crossings=crossings,
        truth=true_counts,
        found=found_counts,
    )
