"""Conflicts found against conflicts staged: the conflicts pipeline scored on a generated scene.

The *true* conflicts are what :func:`core.measures.find_conflicts` finds on the scene's true
trajectories (``Scene.truth``, the Trajectories-file columns); the *found* conflicts are what it
finds, with the same (default) settings and zones, on the trajectories the production pipeline
(:func:`core.tracking.pipeline.run`) makes from the scene's detections — except the velocities and headings: the
truth's are exact and measured as they are (``ConflictSettings.recent_velocity_s`` 0, the file's headings), the
tracks' as the app measures its tracked trajectories (``ConflictSettings.for_tracked``: the mean speed over the last
0.3 s, a standing vehicle turned off its lane measured along it).

Matching: every track is given, frame by frame, the true road user it is matched to by the
harness's CLEAR-MOT matching (:func:`.metrics.clear_mot`: Hungarian within 1 m for pedestrians,
2 m for vehicles, correspondences kept while valid). A found conflict stands for the pair of true
road users its two tracks are matched to most often over its conflict period (± 0.5 s); it
matches a true conflict of the same pair whose period overlaps its own within ``time_tol_s``
(1 s), one to one, closest min-TTC times first. Only conflicts whose point ``(x, y)`` lies in the
study area count: a true one outside is not expected, a found one outside is neither right nor
wrong unless it matches a true one inside.

Reported (:class:`ConflictReport`): precision and recall, counts per severity and the severity
confusion, and for matched conflicts the min-TTC error ``found - true`` (mean absolute, max
absolute, mean) for pedestrian and vehicle-vehicle conflicts, and the PET error where both have a
PET. The same errors over *candidates* (both tables re-classified at TTC <= 3 s) show the error
without the selection at the 1.5 s threshold. The staging's design log is compared with the
truth's conflicts of the staged pairs.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt
import pandas as pd

from core.classes import CLASS_CATEGORY, VEHICLE
from core.geometry import points_in_polygon
from core.measures import (
    ConflictSettings,
    ConflictTable,
    find_conflicts,
    trajectories_from_frame,
    zones_from_site,
)

from .evaluate import build_frames
from .metrics import DEFAULT_GATES, clear_mot

FloatArray = npt.NDArray[np.float64]

VEHICLES = frozenset(name for name, category in CLASS_CATEGORY.items() if category == VEHICLE)
#: Min-TTC error target for pedestrian conflicts (issue 6), seconds.
PEDESTRIAN_TTC_TARGET_S = 0.2


def track_identities(
    truth: pd.DataFrame, trajectories: pd.DataFrame, gates: tuple[float, float] = DEFAULT_GATES
) -> pd.DataFrame:
    """Per (track, frame), the true road user the track is matched to (CLEAR-MOT matching over
    the whole plane). Returns columns ``track_id, frame, t, true_id`` (matched rows only)."""
    if truth.empty or trajectories.empty:
        return pd.DataFrame({"track_id": [], "frame": [], "t": [], "true_id": []})
    f0 = int(truth["frame"].min())
    n = int(truth["frame"].max()) - f0 + 1
    gt = truth.assign(q=truth["frame"] - f0)
    pred = trajectories.assign(q=trajectories["frame"] - f0)
    pred = pred[(pred["q"] >= 0) & (pred["q"] < n)]
    everywhere = np.array([[-1e6, -1e6], [1e6, -1e6], [1e6, 1e6], [-1e6, 1e6]])
    frames, g_rows, p_rows = build_frames(gt, pred, n, everywhere)
    mot = clear_mot(frames, gates)
    k = np.array([p[0] for p in mot.pairs], np.int64)
    rows = []
    for kk in np.unique(k):
        sel = [p for p in mot.pairs if p[0] == kk]
        g = g_rows[kk]["track_id"].to_numpy()[[p[1] for p in sel]]
        pr = p_rows[kk].iloc[[p[2] for p in sel]]
        rows.append(
            pd.DataFrame(
                {
                    "track_id": pr["track_id"].to_numpy(),
                    "frame": pr["frame"].to_numpy(),
                    "t": pr["t"].to_numpy(),
                    "true_id": g,
                }
            )
        )
    return (
        pd.concat(rows, ignore_index=True)
        if rows
        else pd.DataFrame({"track_id": [], "frame": [], "t": [], "true_id": []})
    )


def _identity(ident: pd.DataFrame, track: Any, t0: float, t1: float) -> int:
    """The true id a track is matched to most often between ``t0`` and ``t1`` (-1: never)."""
    m = ident[(ident["track_id"] == track) & (ident["t"] >= t0) & (ident["t"] <= t1)]
    if m.empty:
        return -1
    return int(m["true_id"].mode().iloc[0])


def kind_of(first_class: str, second_class: str) -> str:
    """``pedestrian``, ``vehicle-vehicle`` or ``cyclist`` (cyclist-vehicle) for a class pair."""
    classes = {first_class, second_class}
    if "person" in classes:
        return "pedestrian"
    if classes <= VEHICLES:
        return "vehicle-vehicle"
    return "cyclist"


def match_conflicts(
    found: pd.DataFrame, truth: pd.DataFrame, ident: pd.DataFrame, time_tol_s: float = 1.0
) -> tuple[list[tuple[int, int]], list[tuple[int, int]]]:
    """One-to-one matches ``(found row, truth row)`` (positional) and each found row's true pair.

    Returns ``(matches, pairs)``; ``pairs[i]`` is found row ``i``'s ``(true id, true id)``.
    """
    pairs = []
    for r in found.itertuples(index=False):
        t0, t1 = float(r.t_start) - 0.5, float(r.t_end) + 0.5
        pairs.append((_identity(ident, int(r.first_id), t0, t1), _identity(ident, int(r.second_id), t0, t1)))
    options = []
    t_first = truth["first_id"].astype(np.int64).to_numpy()
    t_second = truth["second_id"].astype(np.int64).to_numpy()
    for i, (r, (a, b)) in enumerate(zip(found.itertuples(index=False), pairs, strict=True)):
        if a < 0 or b < 0:
            continue
        same = ((t_first == a) & (t_second == b)) | ((t_first == b) & (t_second == a))
        overlap = (truth["t_start"].to_numpy() - time_tol_s <= float(r.t_end)) & (
            truth["t_end"].to_numpy() + time_tol_s >= float(r.t_start)
        )
        for jj in np.flatnonzero(same & overlap).tolist():
            options.append((abs(float(r.t_min_ttc) - float(truth["t_min_ttc"].iloc[jj])), i, int(jj)))
    matches: list[tuple[int, int]] = []
    used_f: set[int] = set()
    used_t: set[int] = set()
    for _, i, j in sorted(options):
        if i not in used_f and j not in used_t:
            matches.append((i, j))
            used_f.add(i)
            used_t.add(j)
    return matches, pairs


@dataclass
class ErrorStats:
    """Errors ``found - true`` (s) of one group of matched conflicts."""

    n: int
    mae: float
    max_abs: float
    bias: float

    @classmethod
    def of(cls, err: FloatArray) -> ErrorStats:
        e = np.asarray(err, np.float64)
        e = e[np.isfinite(e)]
        if e.size == 0:
            return cls(0, float("nan"), float("nan"), float("nan"))
        return cls(int(e.size), float(np.mean(np.abs(e))), float(np.max(np.abs(e))), float(np.mean(e)))


@dataclass
class ConflictReport:
    """Scores of one scene (see the module docstring)."""

    n_true: int
    n_found: int
    n_matched: int
    severity: pd.DataFrame  # rows: true severity (and "none"), columns: found severity (and "missed")
    ttc_error: dict[str, ErrorStats]
    pet_error: dict[str, ErrorStats]
    candidate_ttc_error: dict[str, ErrorStats]
    staged: pd.DataFrame
    matched: pd.DataFrame = field(default_factory=pd.DataFrame)
    lists: pd.DataFrame = field(default_factory=pd.DataFrame)
    near_threshold: dict[str, int] = field(default_factory=dict)

    @property
    def precision(self) -> float:
        """Matched found conflicts / found conflicts in the study area."""
        return self.n_matched / max(self.n_found, 1)

    @property
    def recall(self) -> float:
        """Matched true conflicts / true conflicts in the study area."""
        return self.n_matched / max(self.n_true, 1)

    def markdown(self) -> str:
        """Markdown tables of the report."""
        out = [
            f"true conflicts {self.n_true}, found {self.n_found}, matched {self.n_matched}: "
            f"precision {self.precision:.3f}, recall {self.recall:.3f}",
            "",
            "| true \\ found | " + " | ".join(self.severity.columns) + " |",
            "|---" * (len(self.severity.columns) + 1) + "|",
        ]
        for name, row in self.severity.iterrows():
            out.append(f"| {name} | " + " | ".join(str(int(v)) for v in row.to_numpy()) + " |")
        if self.near_threshold:
            nt = self.near_threshold
            out += [
                "",
                f"near the threshold (within {NEAR_THRESHOLD_S:g} s above it on the other side): "
                f"{nt['false_alarms_near']} of {nt['false_alarms']} found conflicts with no true one are pairs whose "
                f"true min TTC is just above the threshold; {nt['misses_near']} of {nt['misses']} missed true "
                "conflicts were found just above it",
            ]
        if len(self.lists):
            out += [
                "",
                "| list (found, in the study area) | n | true conflict | true overlap | true needs a look "
                "| no true flag |",
                "|---|---|---|---|---|---|",
            ]
            for r in self.lists.itertuples(index=False):
                out.append(
                    f"| {r.listing} | {r.n} | {r.true_conflict} | {r.true_overlap} | {r.true_needs_look} | "
                    f"{r.no_true_flag} |"
                )
        out += ["", "| error (found - true), s | n | mean abs | max abs | mean |", "|---|---|---|---|---|"]
        for label, table in (
            ("min TTC", self.ttc_error),
            ("PET", self.pet_error),
            ("min TTC, candidates <= 3 s", self.candidate_ttc_error),
        ):
            for kind, st in table.items():
                out.append(f"| {label}, {kind} | {st.n} | {st.mae:.3f} | {st.max_abs:.3f} | {st.bias:+.3f} |")
        if len(self.staged):
            out += [
                "",
                "| staged | n | truth has it (TTC <= 3 s) | truth conflict (<= 1.5 s) | "
                "mean abs (truth - design), s | max abs |",
                "|---|---|---|---|---|---|",
            ]
            for kind, g in self.staged.groupby("kind"):
                d = (g["truth_ttc"] - g["design_s"]).abs()
                out.append(
                    f"| {kind} | {len(g)} | {int(g['truth_ttc'].notna().sum())} | "
                    f"{int((g['truth_ttc'] <= 1.5).sum())} | {d.mean():.3f} | {d.max():.3f} |"
                )
        return "\n".join(out)


def _inside(df: pd.DataFrame, area: FloatArray) -> npt.NDArray[np.bool_]:
    if df.empty:
        return np.zeros(0, bool)
    return points_in_polygon(area, df[["x", "y"]].to_numpy(np.float64))


def _errors(
    found: pd.DataFrame, truth: pd.DataFrame, matches: list[tuple[int, int]], column: str
) -> dict[str, ErrorStats]:
    groups: dict[str, list[float]] = {"pedestrian": [], "vehicle-vehicle": [], "cyclist": []}
    for i, j in matches:
        t = truth.iloc[j]
        groups[kind_of(str(t["first_class"]), str(t["second_class"]))].append(
            float(found[column].iloc[i]) - float(t[column])
        )
    return {k: ErrorStats.of(np.array(v)) for k, v in groups.items()}


def staged_versus_truth(staged: pd.DataFrame, truth_candidates: pd.DataFrame) -> pd.DataFrame:
    """Each staged event with the min TTC of the truth's candidate (TTC <= 3 s) on the same pair
    from 3 s before to 6 s after the design time (NaN: the truth has none)."""
    out = staged.copy()
    ttc = []
    for r in staged.itertuples(index=False):
        a, b = int(r.first_id), int(r.second_id)
        c = truth_candidates
        same = ((c["first_id"] == a) & (c["second_id"] == b)) | ((c["first_id"] == b) & (c["second_id"] == a))
        near = same & (c["t_min_ttc"] >= r.t - 3.0) & (c["t_min_ttc"] <= r.t + 6.0)
        ttc.append(float(c.loc[near, "ttc"].min()) if near.any() else float("nan"))
    out["truth_ttc"] = ttc
    return out


def _as_int_ids(df: pd.DataFrame) -> pd.DataFrame:
    return df.assign(first_id=df["first_id"].astype(np.int64), second_id=df["second_id"].astype(np.int64))


def conflict_tables(
    truth: pd.DataFrame, trajectories: pd.DataFrame, site: dict[str, Any], settings: ConflictSettings | None = None
) -> tuple[ConflictTable, ConflictTable]:
    """The conflicts of the true and of the tracked trajectories, same settings and zones; the truth's with its
    exact velocities and headings (``recent_velocity_s`` 0: the true TTC is the instantaneous one; the file's
    headings), the tracks' with the settings' estimates (default :meth:`ConflictSettings.for_tracked`)."""
    zones = zones_from_site(site)
    tracked = trajectories.assign(heading_deg=trajectories["heading_deg"].fillna(0.0))  # as `analyze` does
    settings = settings or ConflictSettings().for_tracked()
    return (
        find_conflicts(
            trajectories_from_frame(truth),
            settings=settings.replace(recent_velocity_s=0.0, lane_headings=False),
            zones=zones,
        ),
        find_conflicts(trajectories_from_frame(tracked), settings=settings, zones=zones),
    )


def evaluate_conflicts(
    truth: pd.DataFrame,
    trajectories: pd.DataFrame,
    site: dict[str, Any],
    area: FloatArray,
    *,
    staged: pd.DataFrame | None = None,
    settings: ConflictSettings | None = None,
    time_tol_s: float = 1.0,
) -> ConflictReport:
    """Score the conflicts of ``trajectories`` against those of ``truth`` (module docstring).

    Args:
        truth: the scene's true trajectories (design.md columns, ``track_id`` = true id).
        trajectories: the pipeline's (design.md columns, ``frame`` on the truth's grid).
        site: the Site-file dict (its zones are used).
        area: (M, 2) study-area polygon, plan metres.
        staged: the staging's design log (``Scene.staged``), or None.
        settings: conflict settings (default: the study defaults, SSAM thresholds).
    """
    true_table, found_table = conflict_tables(truth, trajectories, site, settings)
    ident = track_identities(truth, trajectories)
    true_c = _as_int_ids(true_table.conflicts).reset_index(drop=True)
    found_c = found_table.conflicts.reset_index(drop=True)
    matches, _ = match_conflicts(found_c, true_c, ident, time_tol_s)
    t_in, f_in = _inside(true_c, area), _inside(found_c, area)
    matches = [(i, j) for i, j in matches if t_in[j]]
    matched_f = {i for i, _ in matches}
    counted_f = [i for i in range(len(found_c)) if f_in[i] or i in matched_f]
    # Severity confusion over the conflicts that count.
    sev = ["serious", "conflict"]
    conf = pd.DataFrame(0, index=[*sev, "none"], columns=[*sev, "missed"])
    by_truth = {j: i for i, j in matches}
    for j in np.flatnonzero(t_in).tolist():
        fs = found_c["severity"].iloc[by_truth[j]] if j in by_truth else "missed"
        conf.loc[true_c["severity"].iloc[j], fs] += 1
    for i in counted_f:
        if i not in matched_f:
            conf.loc["none", found_c["severity"].iloc[i]] += 1
    # Errors over candidates: both tables re-classified at the candidate threshold.
    cand_t = _as_int_ids(true_table.reclassify(ttc_conflict_s=true_table.settings.candidate_ttc_s).conflicts)
    cand_f = found_table.reclassify(ttc_conflict_s=found_table.settings.candidate_ttc_s).conflicts
    cand_t, cand_f = cand_t.reset_index(drop=True), cand_f.reset_index(drop=True)
    cm, _ = match_conflicts(cand_f, cand_t, ident, time_tol_s)
    ct_in = _inside(cand_t, area)
    cm = [(i, j) for i, j in cm if ct_in[j]]
    matched_rows = pd.DataFrame(
        [
            {
                "true_first": true_c["first_id"].iloc[j],
                "true_second": true_c["second_id"].iloc[j],
                "kind": kind_of(str(true_c["first_class"].iloc[j]), str(true_c["second_class"].iloc[j])),
                "t_true": true_c["t_min_ttc"].iloc[j],
                "t_found": found_c["t_min_ttc"].iloc[i],
                "ttc_true": true_c["ttc"].iloc[j],
                "ttc_found": found_c["ttc"].iloc[i],
                "pet_true": true_c["pet"].iloc[j],
                "pet_found": found_c["pet"].iloc[i],
            }
            for i, j in matches
        ]
    )
    staged_cmp = staged_versus_truth(staged, cand_t) if staged is not None and len(staged) else pd.DataFrame()
    near = _near_threshold(
        found_c, true_c, (matches, cm), (cand_f, cand_t), (f_in, t_in), found_table.settings.ttc_conflict_s
    )
    return ConflictReport(
        n_true=int(np.count_nonzero(t_in)),
        n_found=len(counted_f),
        n_matched=len(matches),
        severity=conf,
        ttc_error=_errors(found_c, true_c, matches, "ttc"),
        pet_error=_errors(found_c, true_c, matches, "pet"),
        candidate_ttc_error=_errors(cand_f, cand_t, cm, "ttc"),
        staged=staged_cmp,
        matched=matched_rows,
        lists=_lists(found_table, true_table, ident, area, time_tol_s),
        near_threshold=near,
    )


#: A false alarm (a miss) is "near the threshold" when the same pair's other min TTC is at most this much above it.
NEAR_THRESHOLD_S = 0.3


def _near_threshold(
    found_c: pd.DataFrame,
    true_c: pd.DataFrame,
    matchings: tuple[list[tuple[int, int]], list[tuple[int, int]]],
    candidates: tuple[pd.DataFrame, pd.DataFrame],
    inside: tuple[npt.NDArray[np.bool_], npt.NDArray[np.bool_]],
    threshold_s: float,
) -> dict[str, int]:
    """How many false alarms and misses sit just across the threshold from their counterpart.

    A found conflict with no true conflict whose pair matches a true *candidate* (TTC <= 3 s) with min TTC in
    ``(threshold, threshold + NEAR_THRESHOLD_S]``, and a missed true conflict whose found candidate lies there:
    errors of the min TTC at the threshold (the TTC error figures measure them), not artefacts.
    """
    (matches, cand_matches), (cand_f, cand_t), (f_in, t_in) = matchings, candidates, inside
    f_row = {cid: i for i, cid in enumerate(cand_f["conflict_id"])}
    t_row = {cid: j for j, cid in enumerate(cand_t["conflict_id"])}
    f_to_t, t_to_f = dict(cand_matches), {j: i for i, j in cand_matches}
    matched_f, matched_t = {i for i, _ in matches}, {j for _, j in matches}

    def just_above(value: float) -> bool:
        return threshold_s < value <= threshold_s + NEAR_THRESHOLD_S

    false_alarms = [i for i in range(len(found_c)) if f_in[i] and i not in matched_f]
    misses = [j for j in range(len(true_c)) if t_in[j] and j not in matched_t]
    near_fa = sum(
        1
        for i in false_alarms
        if (k := f_row.get(found_c["conflict_id"].iloc[i])) in f_to_t
        and just_above(float(cand_t["ttc"].iloc[f_to_t[k]]))
    )
    near_miss = sum(
        1
        for j in misses
        if (k := t_row.get(true_c["conflict_id"].iloc[j])) in t_to_f
        and just_above(float(cand_f["ttc"].iloc[t_to_f[k]]))
    )
    return {
        "false_alarms": len(false_alarms),
        "false_alarms_near": near_fa,
        "misses": len(misses),
        "misses_near": near_miss,
    }


def _lists(
    found_table: ConflictTable, true_table: ConflictTable, ident: pd.DataFrame, area: FloatArray, time_tol_s: float
) -> pd.DataFrame:
    """Per found list (needs a look, overlaps; in the study area): how many, and what their true counterpart
    is (a true conflict, a true overlap, a true needs-a-look flag, or none)."""
    truth = _as_int_ids(true_table.flags).reset_index(drop=True)
    rows = []
    for listing in ("needs_look", "overlap"):
        found = found_table.flags[found_table.flags["listing"] == listing].reset_index(drop=True)
        matches, _ = match_conflicts(found, truth, ident, time_tol_s)
        inside = _inside(found, area)
        kinds = [str(truth["listing"].iloc[j]) for i, j in matches if inside[i]]
        n = int(np.count_nonzero(inside))
        rows.append(
            {
                "listing": listing,
                "n": n,
                "true_conflict": kinds.count("conflict"),
                "true_overlap": kinds.count("overlap"),
                "true_needs_look": kinds.count("needs_look"),
                "no_true_flag": n - len(kinds),
            }
        )
    return pd.DataFrame(rows)
