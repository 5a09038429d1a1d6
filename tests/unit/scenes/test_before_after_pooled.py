"""``python -m simulation before-after --pooled`` (issue 18, item d): the seeds' studies pooled, each side a
group of several studies, on small synthetic studies whose counts are worked out by hand (no scene is
simulated: :func:`simulation.before_after.scene_study` is replaced by a table of them)."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from scipy.stats import binomtest, norm, t

from core.measures.before_after import StudyInput, compare
from core.measures.counts import COUNT_COLUMNS
from core.measures.exposure import conflict_movements
from simulation import before_after
from simulation.before_after import alternate, pooled_tables, scene_check

CROSSWALK = "Crosswalk East"
CONFLICT_KEYS = ("t_min_ttc", "x", "y", "conflict_type", "first_class", "second_class", "first_movement",
                 "second_movement", "severity", "zone")  # fmt: skip
#: A pedestrian near-miss on the crosswalk: (type, first class, second class, movements, zone).
PED = ("pedestrian", "person", "car", "walk NB", "EB right, lane 1", CROSSWALK)
QUARTER = 900.0


def _study(conflicts: int, entering: int, crossings: int) -> StudyInput:
    """One quarter-hour study: ``conflicts`` pedestrian near-misses on the crosswalk, ``entering`` vehicles
    (all EB right) and ``crossings`` pedestrians on the crosswalk."""
    rows = [(float(k), 1.0, 2.0, *PED[:5], "serious", PED[5]) for k in range(conflicts)]
    frame = pd.DataFrame(rows, columns=list(CONFLICT_KEYS))
    counts = pd.DataFrame(
        [(0.0, QUARTER, "EB", "right", "car", entering),
         (0.0, QUARTER, "", f"crosswalk:{CROSSWALK}:NB", "person", crossings)],
        columns=list(COUNT_COLUMNS),
    ).astype({"interval_start": float, "interval_s": float, "count": np.int64})  # fmt: skip
    return StudyInput(conflict_movements(frame, crosswalks=(CROSSWALK,)), counts)


# Seed s's "before" study and (seed s + 1000) its "after" one: 10, 20, 30 near-misses over 1,000 entering
# vehicles each before; 5, 10, 15 over 1,200 each after (traffic grew by a fifth); 100 crossings each.
BEFORE = {1: _study(10, 1000, 100), 2: _study(20, 1000, 100), 3: _study(30, 1000, 100)}
AFTER = {1: _study(5, 1200, 100), 2: _study(10, 1200, 100), 3: _study(15, 1200, 100)}
SEEDS = (1, 2, 3)


def _row(table: pd.DataFrame, group: str, conflict_type: str) -> pd.Series:
    return table.set_index(["group", "conflict_type"]).loc[(group, conflict_type)]


def test_alternate_seeds_split_by_position() -> None:
    assert alternate([1, 2, 3, 4, 5]) == ([1, 3, 5], [2, 4])
    assert alternate([7, 3]) == ([7], [3])
    assert alternate([4]) == ([4], [])  # one seed: no pooled same-rate comparison


def test_the_pooled_change_is_the_summed_counts_over_the_summed_exposures_with_a_dispersion() -> None:
    tables = pooled_tables(SEEDS, BEFORE, AFTER)
    everything = _row(tables["changed"], "all", "")
    assert (everything["before_studies"], everything["after_studies"]) == (3, 3)
    assert (everything["before_conflicts"], everything["before_exposure"]) == (60, 3000.0)
    assert (everything["after_conflicts"], everything["after_exposure"]) == (30, 3600.0)
    assert everything["ratio"] == pytest.approx((30 / 3600) / (60 / 3000))  # 0.4167, not a mean of ratios
    # Before: rate 0.02, 20 expected a study: X² = (10² + 0 + 10²) / 20 = 10; after: rate 1/120, 10 expected:
    # X² = (5² + 0 + 5²) / 10 = 5. df = 6 studies - 2 = 4: φ = 15 / 4 = 3.75.
    assert everything["dispersion"] == pytest.approx(3.75)
    # The effective counts 60 / 3.75 = 16 and 30 / 3.75 = 8: the exact test of 8 of 24 at p0 = 3600 / 6600,
    # the central p-value (twice the smaller tail: 8 is below 24 · 6 / 11) referred to Student's t on 4
    # degrees of freedom through its normal score.
    exact = 2 * binomtest(8, 24, 3600 / 6600, alternative="less").pvalue
    assert everything["p_value"] == pytest.approx(2 * t.sf(norm.isf(exact / 2), 4), rel=1e-6)
    assert everything["p_value"] > exact  # the dispersion weakens the test
    # On the crosswalks: the same conflicts per 1,000 crossings (300 a side): a ratio of exactly a half.
    crosswalks = _row(tables["changed"], "crosswalks", "pedestrian")
    assert (crosswalks["before_exposure"], crosswalks["after_exposure"]) == (300.0, 300.0)
    assert crosswalks["ratio"] == pytest.approx(0.5) and crosswalks["dispersion"] == pytest.approx(3.75)
    # Pooling is what compare does with several studies a side, nothing else.
    pd.testing.assert_frame_equal(tables["changed"], compare(list(BEFORE.values()), list(AFTER.values())))


def test_the_pooled_same_rate_compares_alternate_seeds_before_studies() -> None:
    same = _row(pooled_tables(SEEDS, BEFORE, AFTER)["same"], "all", "")
    # Seeds 1 and 3 (10 + 30 over 2,000) against seed 2 (20 over 1,000): the same rate.
    assert (same["before_studies"], same["before_conflicts"], same["before_exposure"]) == (2, 40, 2000.0)
    assert (same["after_studies"], same["after_conflicts"], same["after_exposure"]) == (1, 20, 1000.0)
    assert same["ratio"] == pytest.approx(1.0) and same["p_value"] == 1.0 and not same["significant"]
    # 10 and 30 with 20 expected each: X² = 10 on one degree of freedom (the lone study has none).
    assert same["dispersion"] == pytest.approx(10.0)
    assert "same" not in pooled_tables((1,), BEFORE, AFTER)


def test_the_pooled_rows_reuse_the_per_seed_studies(monkeypatch: pytest.MonkeyPatch) -> None:
    calls: list[tuple[int, float, int]] = []

    def fake_study(seed: int, seconds: float, staged: int) -> StudyInput:
        calls.append((seed, seconds, staged))
        return BEFORE[seed] if seed < 1000 else AFTER[seed - 1000]

    monkeypatch.setattr(before_after, "scene_study", fake_study)
    lines, tally, pooled = scene_check(SEEDS, 120.0, pooled=True)
    # Each scene simulated once: 3 before (10 staged in 120 s) and 3 after (5), whatever is pooled.
    assert sorted(calls) == [(1, 120.0, 10), (2, 120.0, 10), (3, 120.0, 10),
                             (1001, 120.0, 5), (1002, 120.0, 5), (1003, 120.0, 5)]  # fmt: skip
    assert len(lines) == 3 * 3 + 2 * 3  # per seed and consecutive pairs, three groups each
    assert len(pooled) == 2 * 3 and all(row.endswith(" |") for row in pooled)
    changed_all = next(row for row in pooled if row.startswith("| seeds 1 2 3:") and "| all  |" in row)
    assert "| 60 / 3,000 | 30 / 3,600 | 0.42 [" in changed_all and changed_all.endswith("| 3.75 |")
    assert tally["pooled changed all"][1] == 1 and tally["pooled same all"] == (0, 1)
    assert tally["changed all"][1] == 3 and tally["same all"][1] == 2
    _, _, none = scene_check(SEEDS, 120.0)
    assert none == [] and len(calls) == 12
