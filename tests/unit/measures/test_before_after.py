"""Before / after (issue 18, item 4): the conditional binomial test of two Poisson rates with answers worked
out by hand (a ratio of exactly 1 has p = 1; 8 against 2; 3 against none over three times the exposure),
scipy's binomtest and exact intervals as the reference, zero events, the quasi-Poisson dispersion of several
studies, and the per-group table of two studies (all, by type, on the crosswalks, by movement pair) with its
exposures — the empty case included."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
from scipy.stats import binomtest, chi2, norm, t

from core.measures.before_after import (
    ALPHA,
    COMPARE_COLUMNS,
    CROSSINGS,
    ENTERING,
    NONE_BEFORE,
    NOTHING,
    OFF_CROSSWALKS,
    PAIR_EXPOSURE,
    StudyInput,
    binomial_tails,
    clopper_pearson,
    compare,
    dispersion,
    pair_exposure,
    poisson_interval,
    rate_interval,
    rate_ratio_test,
    t_level,
)
from core.measures.breakdowns import by_movement_pair
from core.measures.counts import COUNT_COLUMNS
from core.measures.exposure import conflict_movements
from simulation.before_after import poisson_check

CROSSWALKS = ("Crosswalk East",)
CONFLICT_KEYS = ("t_min_ttc", "x", "y", "conflict_type", "first_class", "second_class", "first_movement",
                 "second_movement", "severity", "zone")  # fmt: skip
QUARTER = 900.0


# --- The test of two rates ----------------------------------------------------------------------


@pytest.mark.parametrize(
    ("n1", "e1", "n2", "e2"), [(10, 1000.0, 10, 1000.0), (2, 1000.0, 4, 2000.0), (3, 500.0, 9, 1500.0)]
)
def test_a_ratio_of_exactly_one_has_p_one(n1, e1, n2, e2) -> None:
    test = rate_ratio_test(n1, e1, n2, e2)
    assert test.ratio == pytest.approx(1.0)
    assert test.p_value == 1.0 and not test.significant
    assert test.low < 1.0 < test.high and test.change_pct == pytest.approx(0.0)


def test_eight_before_and_two_after_over_the_same_exposure_by_hand() -> None:
    # n = 10, p0 = 1/2: P(X <= 2) = (1 + 10 + 45) / 1024; two-sided p = twice that.
    test = rate_ratio_test(8, 1000.0, 2, 1000.0)
    assert test.ratio == pytest.approx(0.25) and test.change_pct == pytest.approx(-75.0)
    assert test.p_value == pytest.approx(2 * 56 / 1024)
    assert not test.significant


def test_three_before_and_none_after_over_three_times_the_exposure_by_hand() -> None:
    # p0 = 3000 / 4000 = 3/4: P(X <= 0 | n = 3) = (1/4)³, p = 2/64; the upper bound of p is 1 - 0.025^(1/3)
    # (Clopper-Pearson with k = 0), mapped to the ratio by p / (1 - p) · E1 / E2.
    test = rate_ratio_test(3, 1000.0, 0, 3000.0)
    assert test.ratio == 0.0 and test.change_pct == -100.0
    assert test.p_value == pytest.approx(2 / 64) and test.significant
    p_high = 1 - 0.025 ** (1 / 3)
    assert test.low == 0.0
    assert test.high == pytest.approx(p_high / (1 - p_high) / 3)


@pytest.mark.parametrize(
    ("n1", "e1", "n2", "e2"), [(20, 1000.0, 10, 1000.0), (31, 1200.0, 12, 900.0), (4, 50.0, 17, 80.0)]
)
def test_the_p_value_and_the_interval_are_scipys_exact_binomial_ones(n1, e1, n2, e2) -> None:
    test = rate_ratio_test(n1, e1, n2, e2)
    p0 = e2 / (e1 + e2)
    less = binomtest(n2, n1 + n2, p0, alternative="less").pvalue
    greater = binomtest(n2, n1 + n2, p0, alternative="greater").pvalue
    assert test.p_value == pytest.approx(min(1.0, 2 * min(less, greater)), rel=1e-9)
    ci = binomtest(n2, n1 + n2, p0).proportion_ci(confidence_level=1 - ALPHA, method="exact")
    assert test.low == pytest.approx(ci.low / (1 - ci.low) * e1 / e2, rel=1e-9)
    assert test.high == pytest.approx(ci.high / (1 - ci.high) * e1 / e2, rel=1e-9)
    # Significant exactly when the interval leaves out 1.
    assert test.significant == (not test.low <= 1.0 <= test.high)


def test_the_binomial_tails_and_interval_are_scipys() -> None:
    below, above = binomial_tails(3, 10, 0.4)
    assert below == pytest.approx(binomtest(3, 10, 0.4, alternative="less").pvalue)
    assert above == pytest.approx(binomtest(3, 10, 0.4, alternative="greater").pvalue)
    ci = binomtest(3, 10).proportion_ci(method="exact")
    assert clopper_pearson(3, 10) == pytest.approx((ci.low, ci.high))
    assert clopper_pearson(0, 0) == (0.0, 1.0)


def test_the_poisson_interval_is_garwoods() -> None:
    # The chi-square form: [χ²(α/2; 2n) / 2, χ²(1 - α/2; 2n + 2) / 2].
    low, high = poisson_interval(7)
    assert low == pytest.approx(chi2.ppf(0.025, 14) / 2) and high == pytest.approx(chi2.ppf(0.975, 16) / 2)
    assert poisson_interval(0) == pytest.approx((0.0, -math.log(0.025)))  # 3.69 with no event
    rate, r_low, r_high = rate_interval(7, 2000.0)
    assert rate == pytest.approx(3.5) and (r_low, r_high) == pytest.approx((low / 2, high / 2))
    with pytest.raises(ValueError, match="not negative"):
        poisson_interval(-1)


def test_zero_events_on_a_side_and_on_both_and_no_exposure() -> None:
    none_after = rate_ratio_test(5, 1000.0, 0, 1000.0)
    assert none_after.ratio == 0.0 and none_after.p_value == pytest.approx(2 / 32) and math.isfinite(none_after.high)
    none_before = rate_ratio_test(0, 1000.0, 5, 1000.0)
    assert none_before.ratio == math.inf and none_before.high == math.inf and none_before.low > 0
    assert none_before.p_value == pytest.approx(2 / 32)
    nothing = rate_ratio_test(0, 1000.0, 0, 1000.0)
    assert math.isnan(nothing.ratio) and (nothing.low, nothing.high) == (0.0, math.inf)
    assert nothing.p_value == 1.0 and not nothing.significant
    for e1, e2 in ((0.0, 1000.0), (1000.0, math.nan)):
        unknown = rate_ratio_test(3, e1, 4, e2)
        assert all(math.isnan(v) for v in (unknown.ratio, unknown.low, unknown.high, unknown.p_value))
        assert not unknown.significant
    assert all(math.isnan(v) for v in rate_interval(3, 0.0))


def test_a_dispersion_widens_the_interval_and_weakens_the_test() -> None:
    poisson = rate_ratio_test(40, 1000.0, 20, 1000.0)
    wider = rate_ratio_test(40, 1000.0, 20, 1000.0, dispersion=2.0)
    assert wider.ratio == poisson.ratio == 0.5
    assert wider.low < poisson.low and wider.high > poisson.high and wider.p_value > poisson.p_value
    # Dividing by φ = 2 is the test of the halved counts: 20 against 10.
    assert wider.p_value == pytest.approx(rate_ratio_test(20, 1000.0, 10, 1000.0).p_value)
    assert rate_ratio_test(40, 1000.0, 20, 1000.0, dispersion=0.5).p_value == poisson.p_value  # never below 1


def test_an_estimated_dispersion_is_referred_to_students_t() -> None:
    assert t_level(0.95, 0) == 0.95
    assert t_level(0.95, 4) == pytest.approx(2 * norm.cdf(t.ppf(0.975, 4)) - 1)  # 0.9945
    exact = rate_ratio_test(40, 1000.0, 20, 1000.0, dispersion=2.0)
    on_t = rate_ratio_test(40, 1000.0, 20, 1000.0, dispersion=2.0, df=4)
    assert on_t.p_value == pytest.approx(2 * t.sf(norm.isf(exact.p_value / 2), 4))
    assert on_t.low < exact.low and on_t.high > exact.high and on_t.ratio == exact.ratio
    assert on_t.low == pytest.approx(
        rate_ratio_test(40, 1000.0, 20, 1000.0, dispersion=2.0, level=t_level(0.95, 4)).low
    )
    # Counts that vary no more than Poisson's: the exact Poisson test, whatever df.
    assert rate_ratio_test(40, 1000.0, 20, 1000.0, dispersion=1.0, df=4) == rate_ratio_test(40, 1000.0, 20, 1000.0)


def test_the_dispersion_of_several_studies_by_hand() -> None:
    # Before: 10 and 30 over 1,000 each (rate 0.02, expected 20 and 20): X² = (100 + 100) / 20 = 10;
    # after: one study (no degree of freedom). df = 3 studies - 2 = 1: φ = 10.
    assert dispersion([[(10, 1000.0), (30, 1000.0)], [(5, 1000.0)]]) == (pytest.approx(10.0), 1)
    assert dispersion([[(10, 1000.0)], [(5, 1000.0)]]) == (1.0, 0)  # one study a side: Poisson
    assert dispersion([[(20, 1000.0), (20, 1000.0)], [(0, 0.0), (5, 1000.0)]]) == (1.0, 1)  # never below 1
    assert dispersion([]) == (1.0, 0)


# --- Two studies' groups ------------------------------------------------------------------------


def _conflicts(*rows: tuple[object, ...]) -> pd.DataFrame:
    """Conflicts from (t, type, first class, second class, first movement, second movement, zone)."""
    return pd.DataFrame(
        [(t, 1.0, 2.0, kind, c1, c2, m1, m2, "serious", zone) for t, kind, c1, c2, m1, m2, zone in rows],
        columns=list(CONFLICT_KEYS),
    )


def _counts(*rows: tuple[float, str, str, str, int]) -> pd.DataFrame:
    """A counts table from (interval start, approach, movement, class, count), 900 s intervals."""
    return pd.DataFrame([(s, QUARTER, a, m, c, n) for s, a, m, c, n in rows], columns=list(COUNT_COLUMNS)).astype(
        {"interval_start": float, "interval_s": float, "count": np.int64}
    )


def _study(conflicts: pd.DataFrame, counts: pd.DataFrame) -> StudyInput:
    return StudyInput(conflict_movements(conflicts, crosswalks=CROSSWALKS), counts)


PED = ("pedestrian", "person", "car", "walk NB", "EB right, lane 1", "Crosswalk East")
REAR = ("rear_end", "car", "car", "EB through", "EB through", "")
OFF = ("pedestrian", "person", "car", "walk NB", "EB right", "")


def _before() -> StudyInput:
    """Two quarters: EB right 10 then 30 vehicles, 500 EB through in all, 20 then 40 crossings of Crosswalk
    East: 540 entering, 60 crossings, pair exposure EB right × Crosswalk East = 10·20 + 30·40 = 1,400.
    Conflicts: 4 pedestrian on the crosswalk, 6 rear-end, 1 pedestrian off the crosswalks."""
    counts = _counts(
        (0.0, "EB", "right", "car", 10), (900.0, "EB", "right", "car", 30), (0.0, "EB", "through", "car", 500),
        (0.0, "", "crosswalk:Crosswalk East:NB", "person", 20),
        (900.0, "", "crosswalk:Crosswalk East:SB", "person", 40),
    )  # fmt: skip
    rows = [(10.0 * k, *PED) for k in range(4)] + [(100.0 + k, *REAR) for k in range(6)] + [(300.0, *OFF)]
    return _study(_conflicts(*rows), counts)


def _after() -> StudyInput:
    """One quarter: EB right 50, EB through 950 (1,000 entering), 100 crossings: pair exposure 5,000. Conflicts:
    none on the crosswalk, 12 rear-end, 2 crossing (a type the before study did not have)."""
    counts = _counts(
        (0.0, "EB", "right", "car", 50), (0.0, "EB", "through", "car", 950),
        (0.0, "", "crosswalk:Crosswalk East:NB", "person", 100),
    )  # fmt: skip
    cross = ("crossing", "car", "car", "NB through", "EB through", "")
    rows = [(100.0 + k, *REAR) for k in range(12)] + [(200.0, *cross), (210.0, *cross)]
    return _study(_conflicts(*rows), counts)


def test_the_pair_exposure_is_the_breakdowns_one() -> None:
    study = _before()
    assert pair_exposure(study.counts, "EB", "right", "Crosswalk East") == 1400.0
    pairs = by_movement_pair(study.movements, study.counts, QUARTER).set_index("conflict_type")
    assert pairs.loc["pedestrian"].query("movement_b == 'Crosswalk East'")["pair_exposure"].iloc[0] == 1400.0
    assert pair_exposure(study.counts, "WB", "left", "Crosswalk East") == 0.0


def test_two_studies_compared_per_group() -> None:
    table = compare([_before()], [_after()])
    assert list(table.columns) == list(COMPARE_COLUMNS)
    keys = list(zip(table["group"], table["conflict_type"], table["movement_a"], table["movement_b"], strict=True))
    assert keys == [
        ("all", "", "", ""),
        ("type", "rear_end", "", ""), ("type", "crossing", "", ""), ("type", "pedestrian", "", ""),
        ("crosswalks", "pedestrian", "", ""),
        ("pair", "crossing", "EB through", "NB through"), ("pair", "pedestrian", "EB right", "Crosswalk East"),
        ("pair", "pedestrian", "EB right", "off the crosswalks"), ("pair", "rear_end", "EB through", "EB through"),
    ]  # fmt: skip
    row = table.set_index(["group", "conflict_type", "movement_a", "movement_b"])
    everything = row.loc[("all", "", "", "")]
    assert (everything["before_conflicts"], everything["before_exposure"]) == (11, 540.0)
    assert (everything["after_conflicts"], everything["after_exposure"]) == (14, 1000.0)
    assert everything["exposure_of"] == ENTERING
    assert everything["before_per_1000"] == pytest.approx(1000 * 11 / 540)
    assert everything["ratio"] == pytest.approx((14 / 1000) / (11 / 540))
    assert everything["p_value"] == pytest.approx(rate_ratio_test(11, 540.0, 14, 1000.0).p_value)
    assert everything["dispersion"] == 1.0 and everything["before_studies"] == 1
    crossing = row.loc[("type", "crossing", "", "")]
    assert crossing["before_conflicts"] == 0 and crossing["ratio"] == math.inf and crossing["note"] == NONE_BEFORE
    ped = row.loc[("crosswalks", "pedestrian", "", "")]
    assert (ped["before_conflicts"], ped["before_exposure"], ped["after_exposure"]) == (4, 60.0, 100.0)
    assert ped["exposure_of"] == CROSSINGS and ped["after_per_1000"] == 0.0 and ped["after_low"] == 0.0
    pair = row.loc[("pair", "pedestrian", "EB right", "Crosswalk East")]
    assert pair["exposure_of"] == PAIR_EXPOSURE
    assert (pair["before_exposure"], pair["after_exposure"]) == (1400.0, 5000.0)  # 50 × 100 after: no conflict
    assert pair["change_pct"] == -100.0 and pair["p_value"] == pytest.approx(rate_ratio_test(4, 1400, 0, 5000).p_value)
    off = row.loc[("pair", "pedestrian", "EB right", "off the crosswalks")]
    assert off["note"] == OFF_CROSSWALKS and math.isnan(off["before_exposure"]) and math.isnan(off["p_value"])
    assert not off["significant"]
    rear = row.loc[("pair", "rear_end", "EB through", "EB through")]
    assert rear["exposure_of"] == ENTERING and rear["before_exposure"] == 540.0
    assert table["significant"].dtype == bool


def test_a_study_compared_with_itself_changes_nothing() -> None:
    table = compare([_before()], [_before()])
    rated = table[table["note"] != OFF_CROSSWALKS]
    assert (rated["p_value"] == 1.0).all() and not rated["significant"].any()
    assert np.allclose(rated["ratio"], 1.0)


def test_several_studies_a_side_sum_and_estimate_a_dispersion() -> None:
    quiet = _study(_conflicts(), _counts((0.0, "EB", "through", "car", 540)))
    table = compare([_before(), quiet], [_after()]).set_index("group")
    everything = table.loc["all"]
    assert (everything["before_studies"], everything["before_conflicts"], everything["before_exposure"]) == (
        2,
        11,
        1080.0,
    )
    # 11 and 0 over 540 each (expected 5.5 each): X² = 2 · 5.5² / 5.5 = 11, one degree of freedom.
    assert everything["dispersion"] == pytest.approx(11.0)
    phi = rate_ratio_test(11, 1080.0, 14, 1000.0, dispersion=11.0, df=1)
    assert everything["p_value"] == pytest.approx(phi.p_value) and everything["ratio_high"] == pytest.approx(phi.high)


def test_the_empty_case() -> None:
    empty = compare([], [])
    assert list(empty["group"]) == ["all"] and empty.loc[0, "before_studies"] == 0
    assert math.isnan(empty.loc[0, "before_exposure"]) and not empty.loc[0, "significant"]
    nothing = _study(_conflicts(), _counts((0.0, "EB", "through", "car", 100)))
    table = compare([nothing], [nothing])
    assert list(table["group"]) == ["all"] and table.loc[0, "note"] == NOTHING
    assert table.loc[0, "p_value"] == 1.0 and math.isnan(table.loc[0, "ratio"])
    no_counts = _study(_conflicts((1.0, *REAR)), _counts())
    table = compare([no_counts], [_after()]).set_index(["group", "conflict_type"])
    assert table.loc[("all", ""), "note"] == "no exposure counted before: no rate"


def test_the_harness_draws_find_a_halved_rate_and_seldom_a_change_that_is_not_there() -> None:
    """``python -m simulation before-after``'s Poisson draws (400 seeds here): 60 expected conflicts before,
    33 after when halved: the exact test's power is about 0.89 and its false-alarm rate at most 5 %."""
    result = poisson_check(400)
    assert result.detected / result.seeds > 0.8
    assert result.false_alarms / result.seeds <= 0.06
    assert result.poisson_detected == result.detected  # one study a side: Poisson, no dispersion estimated
