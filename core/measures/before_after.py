"""Before / after: the conflict rates of two studies (or two groups of studies) of one site compared, with
exact confidence intervals and a test of the change (pure numpy, scipy and pandas; no Django).

Each study comes as its conflicts (:func:`.exposure.conflict_movements`' table, the caller's review scope) and
its counts table (:data:`.counts.COUNT_COLUMNS`, ``interval_start`` in seconds): the exposure. The groups
compared (one row each, :data:`COMPARE_COLUMNS`), the exposure of each by :mod:`.exposure`'s definitions:

* ``all``: every conflict, per 1,000 **entering vehicles**;
* ``type``: the conflicts of one type, per 1,000 entering vehicles;
* ``crosswalks``: the pedestrian conflicts on the crosswalks, per 1,000 **crossing pedestrians**;
* ``pair``: one movement pair × type (``movement_a``, ``movement_b``: :mod:`.breakdowns`' pairs). A pedestrian
  pair on a crosswalk is per 1,000 of its **pair exposure** (the movement's vehicles × the crosswalk's crossings
  in each interval, summed: :func:`pair_exposure`, the Counts tab's); a pair of two vehicles per 1,000 entering
  vehicles (the Counts tab gives two vehicles no pair exposure); a pedestrian pair off the crosswalks or with a
  vehicle of no known movement has no exposure, so no rate and no test (its conflicts are shown).

Every group seen in either side's studies is compared, with zeros where a side had none of it.

The statistics (docs/measures.md, "Before / after"), for one group with ``n1`` conflicts over exposure ``E1``
before and ``n2`` over ``E2`` after (sums over each side's studies):

* **Rates** ``1000 · n / E`` with the exact (Garwood) Poisson interval: ``[G⁻¹(α/2; n), G⁻¹(1 − α/2; n + 1)]``
  (``G``: the gamma distribution's quantile, shape ``n``, scale 1), per 1,000 of ``E``; 0 events give
  ``[0, −ln(α/2)]`` (3.69 at 95 %).
* **Rate ratio** ``R = (n2 / E2) / (n1 / E1)``; its test is the **conditional binomial test** (exact): given
  ``n = n1 + n2``, ``n2 ~ Binomial(n, p)`` with ``p = E2·R / (E1 + E2·R)``; under ``H0: R = 1``,
  ``p0 = E2 / (E1 + E2)``. The two-sided p-value is twice the smaller tail at ``n2`` (capped at 1; the
  *central* p-value), and the interval on ``R`` is the exact Clopper–Pearson interval on ``p`` mapped by
  ``R = p / (1 − p) · E1 / E2``: so "significant at 5 %" and "the 95 % interval leaves out 1" always agree.
* **Overdispersion.** With one study per side, Poisson is assumed (the counts' variance is their mean). With
  several studies on a side, a quasi-Poisson dispersion ``φ = X² / df`` is estimated from the studies'
  counts: ``X² = Σ (n_i − E_i·r̂)² / (E_i·r̂)`` over every study of both sides (``r̂`` its side's rate), ``df``
  = the number of studies less 2. When ``φ`` > 1, every count is divided by ``φ`` (the effective counts of
  the quasi-likelihood: the same rates, ``φ`` times the variance), the same exact formulas are used on the
  effective counts (the binomial tails and the Clopper–Pearson and Garwood bounds through the regularized
  incomplete beta and gamma functions, defined for counts that are not whole), and, ``φ`` being an estimate,
  the p-value and the intervals are referred to Student's t with ``df`` degrees of freedom instead of the
  normal (:func:`t_level`: the p-value's normal score read on t; the intervals at the level whose normal
  quantile is t's, 99.45 % for 95 % on 4 df). This widens every interval and weakens the test. When the
  studies vary no more than Poisson says (``φ`` ≤ 1), Poisson is assumed, exact: an estimate from a few
  studies never narrows an interval (``φ`` is reported as 1).
* **Change** ``100 · (R − 1)`` %, and ``significant`` when the p-value is below :data:`ALPHA`.

What has no answer is NaN with a note, never a division by zero: no exposure on a side (no rate, no test),
no conflict on either side (``R`` not defined, its interval ``[0, ∞)``, p = 1: nothing to compare), none
before (``R`` infinite, its interval ``[lower, ∞)``; the test still runs).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Final

import numpy as np
import pandas as pd
from scipy.special import betainc, betaincinv, gammaincinv, ndtr, ndtri, stdtr, stdtrit

from .classify import CONFLICT_TYPES
from .exposure import PER, crossing_volumes, vehicle_volumes

#: Significance level of the test; the intervals are ``1 − ALPHA`` (95 %).
ALPHA: Final[float] = 0.05
#: The group kinds, in the table's order (module docstring).
GROUP_KINDS: Final[tuple[str, ...]] = ("all", "type", "crosswalks", "pair")
#: What each exposure counts (the table's ``exposure_of``).
ENTERING: Final[str] = "entering vehicles"
CROSSINGS: Final[str] = "crossing pedestrians"
PAIR_EXPOSURE: Final[str] = "vehicles × crossings"
#: The comparison table (:func:`compare`), one row per group.
SIDE_COLUMNS: Final[tuple[str, ...]] = ("studies", "conflicts", "exposure", "per_1000", "low", "high")
COMPARE_COLUMNS: Final[tuple[str, ...]] = (
    "group", "conflict_type", "movement_a", "movement_b", "exposure_of",
    *(f"before_{c}" for c in SIDE_COLUMNS), *(f"after_{c}" for c in SIDE_COLUMNS),
    "ratio", "ratio_low", "ratio_high", "change_pct", "p_value", "significant", "dispersion", "note",
)  # fmt: skip
#: The notes of a row whose comparison is not (wholly) given.
NOTHING: Final[str] = "no conflict before nor after: nothing to compare"
NONE_BEFORE: Final[str] = "none before: the change has no upper bound"
NO_EXPOSURE: Final[str] = "no exposure counted {side}: no rate"
OFF_CROSSWALKS: Final[str] = "no exposure: pedestrians off the crosswalks, or a vehicle of no known movement"
_KEY: Final[tuple[str, ...]] = ("group", "conflict_type", "movement_a", "movement_b")


@dataclass(frozen=True)
class RatioTest:
    """The rate ratio after / before of one group (module docstring).

    Attributes:
        ratio: ``(n2 / E2) / (n1 / E1)``; ``inf`` with none before, NaN with none on either side or no exposure.
        low, high: its ``1 − ALPHA`` interval (``high`` is ``inf`` with none before).
        p_value: two-sided, of ``H0: ratio = 1`` (NaN without exposure).
        dispersion: ``φ`` the counts were divided by (1: Poisson).
    """

    ratio: float
    low: float
    high: float
    p_value: float
    dispersion: float = 1.0

    @property
    def significant(self) -> bool:
        """The change is significant at :data:`ALPHA` (two-sided): the interval leaves out 1."""
        return math.isfinite(self.p_value) and self.p_value < ALPHA

    @property
    def change_pct(self) -> float:
        """``100 · (ratio − 1)``: −50 for a rate halved (``inf`` with none before, NaN when not defined)."""
        return 100.0 * (self.ratio - 1.0)


def _positive(exposure: float) -> bool:
    return math.isfinite(exposure) and exposure > 0


def poisson_interval(n: float, level: float = 1 - ALPHA) -> tuple[float, float]:
    """The exact (Garwood) interval of a Poisson mean from ``n`` events (``n`` ≥ 0, may be fractional: an
    effective count): ``(G⁻¹(α/2; n), G⁻¹(1 − α/2; n + 1))``, lower 0 for ``n = 0``."""
    if not (math.isfinite(n) and n >= 0):
        raise ValueError(f"a count of events is finite and not negative, not {n}")
    tail = (1.0 - level) / 2.0
    low = float(gammaincinv(n, tail)) if n > 0 else 0.0
    return low, float(gammaincinv(n + 1.0, 1.0 - tail))


def rate_interval(
    n: float, exposure: float, *, dispersion: float = 1.0, level: float = 1 - ALPHA
) -> tuple[float, float, float]:
    """``(rate, low, high)`` per :data:`~.exposure.PER` (1,000) of ``exposure`` from ``n`` events: the
    Garwood interval of the effective count ``n / dispersion``, scaled back; all NaN without exposure."""
    if not _positive(exposure):
        return math.nan, math.nan, math.nan
    low, high = poisson_interval(n / dispersion, level)
    scale = PER * dispersion / exposure
    return PER * n / exposure, low * scale, high * scale


def binomial_tails(k: float, n: float, p: float) -> tuple[float, float]:
    """``(P(X ≤ k), P(X ≥ k))`` of ``X ~ Binomial(n, p)`` through the regularized incomplete beta function
    (so ``k`` and ``n`` may be fractional: effective counts); ``0 ≤ k ≤ n``, ``0 < p < 1``."""
    below = 1.0 if k >= n else float(betainc(n - k, k + 1.0, 1.0 - p))
    above = 1.0 if k <= 0 else float(betainc(k, n - k + 1.0, p))
    return below, above


def clopper_pearson(k: float, n: float, level: float = 1 - ALPHA) -> tuple[float, float]:
    """The exact (Clopper–Pearson) interval of a binomial proportion from ``k`` of ``n`` (may be fractional);
    ``(0, 1)`` for ``n = 0``."""
    tail = (1.0 - level) / 2.0
    low = float(betaincinv(k, n - k + 1.0, tail)) if k > 0 else 0.0
    high = float(betaincinv(k + 1.0, n - k, 1.0 - tail)) if k < n else 1.0
    return low, high


def _odds_ratio(p: float, odds_scale: float) -> float:
    """``p / (1 − p) · odds_scale`` (``inf`` at ``p = 1``)."""
    return math.inf if p >= 1.0 else p / (1.0 - p) * odds_scale


def t_level(level: float, df: int) -> float:
    """The normal-theory level whose quantile is Student's t's with ``df`` degrees of freedom at ``level``
    (``level`` itself for ``df = 0``: no dispersion estimated): 0.9945 for 95 % and 4 df (t = 2.776)."""
    if df <= 0:
        return level
    return float(2.0 * ndtr(stdtrit(df, (1.0 + level) / 2.0)) - 1.0)


def _t_p_value(p: float, df: int) -> float:
    """An exact p-value ``p`` referred to Student's t with ``df`` degrees of freedom through its normal score."""
    if df <= 0 or not math.isfinite(p) or p >= 1.0:
        return p
    z = float(ndtri(1.0 - p / 2.0))
    return float(2.0 * stdtr(df, -z)) if math.isfinite(z) else 0.0


def rate_ratio_test(
    n1: float, e1: float, n2: float, e2: float, *, dispersion: float = 1.0, df: int = 0, level: float = 1 - ALPHA
) -> RatioTest:
    """The conditional binomial test of the ratio of two Poisson rates (module docstring): ``n1`` events over
    exposure ``e1`` before, ``n2`` over ``e2`` after; a ``dispersion`` ``φ`` above 1 divides both counts and,
    estimated on ``df`` > 0 degrees of freedom, refers the p-value and the interval to Student's t
    (:func:`t_level`); ``φ`` ≤ 1 is Poisson (``df`` is not used).

    Returns:
        the :class:`RatioTest`; without exposure on a side every number is NaN; with no event on either
        side the ratio is NaN, its interval ``(0, inf)`` and the p-value 1.
    """
    if min(n1, n2) < 0 or not (math.isfinite(n1) and math.isfinite(n2)):
        raise ValueError(f"counts of events are finite and not negative, not {n1} and {n2}")
    phi = max(float(dispersion), 1.0) if math.isfinite(dispersion) else 1.0
    df = df if phi > 1.0 else 0  # counts that vary no more than Poisson's: Poisson, exact
    if not (_positive(e1) and _positive(e2)):
        return RatioTest(math.nan, math.nan, math.nan, math.nan, phi)
    m1, m2 = n1 / phi, n2 / phi
    m = m1 + m2
    if m == 0:
        return RatioTest(math.nan, 0.0, math.inf, 1.0, phi)
    below, above = binomial_tails(m2, m, e2 / (e1 + e2))
    p_value = _t_p_value(min(1.0, 2.0 * min(below, above)), df)
    p_low, p_high = clopper_pearson(m2, m, t_level(level, df))
    scale = e1 / e2
    ratio = math.inf if n1 == 0 else (n2 / e2) / (n1 / e1)
    return RatioTest(ratio, _odds_ratio(p_low, scale), _odds_ratio(p_high, scale), p_value, phi)


def dispersion(sides: Iterable[Sequence[tuple[float, float]]]) -> tuple[float, int]:
    """``(φ, df)``: the quasi-Poisson dispersion of the studies' counts (module docstring). ``sides``: for each
    side, its studies' ``(conflicts, exposure)``; a study without exposure is left out. ``φ = 1`` (Poisson
    assumed) when ``df = 0`` (one study per side), and never below 1."""
    chi2, df = 0.0, 0
    for studies in sides:
        used = [(float(n), float(e)) for n, e in studies if _positive(float(e))]
        if len(used) < 2:
            continue
        rate = sum(n for n, _ in used) / sum(e for _, e in used)
        df += len(used) - 1
        if rate > 0:
            chi2 += sum((n - e * rate) ** 2 / (e * rate) for n, e in used)
    if df == 0:
        return 1.0, 0
    return max(1.0, chi2 / df), df


# --- The groups of a study -----------------------------------------------------------------------------


@dataclass(frozen=True)
class StudyInput:
    """One study of a side: ``movements``, its conflicts as :func:`.exposure.conflict_movements` gives them;
    ``counts``, its counts table (``interval_start`` in seconds)."""

    movements: pd.DataFrame
    counts: pd.DataFrame


def pair_exposure(counts: pd.DataFrame, approach: str, turn: str, crosswalk: str) -> float:
    """The pair exposure of a vehicle movement ``approach turn`` and a crosswalk: per interval of ``counts``
    the movement's vehicles × the crosswalk's crossings, summed (:mod:`.breakdowns`' ``pair_exposure``)."""
    vehicles = vehicle_volumes(counts)
    crossings = crossing_volumes(counts)
    if not len(vehicles) or not len(crossings):
        return 0.0
    v = vehicles.reset_index()
    v.columns = ["interval_start", "approach", "turn", "v"]
    v = v[(v["approach"] == approach) & (v["turn"] == turn)].groupby("interval_start")["v"].sum()
    c = crossings.reset_index()
    c.columns = ["interval_start", "crosswalk", "p"]
    c = c[c["crosswalk"] == crosswalk].groupby("interval_start")["p"].sum()
    both = pd.concat([v, c], axis=1, join="inner")
    return float((both["v"].astype(float) * both["p"].astype(float)).sum())


def _groups(studies: Sequence[StudyInput]) -> pd.DataFrame:
    """Every group of the studies (:data:`GROUP_KINDS`' order), with what places a pair in the counts."""
    keys: list[tuple[object, ...]] = [("all", "", "", "", ENTERING, False, "", "", "")]
    seen = [str(t) for s in studies for t in s.movements["conflict_type"]]
    types = [t for t in CONFLICT_TYPES if t in seen] + sorted({t for t in seen if t not in CONFLICT_TYPES})
    keys += [("type", t, "", "", ENTERING, False, "", "", "") for t in types]
    crossings = any(len(crossing_volumes(s.counts)) for s in studies)
    on = any(bool((s.movements["pedestrian"] & (s.movements["crosswalk"] != "")).any()) for s in studies)
    if crossings or on:
        keys.append(("crosswalks", "pedestrian", "", "", CROSSINGS, True, "", "", ""))
    cols = ["conflict_type", "movement_a", "movement_b", "pedestrian", "approach", "turn", "crosswalk"]
    frames = [s.movements[cols] for s in studies if len(s.movements)]
    if frames:
        pairs = pd.concat(frames).drop_duplicates(["conflict_type", "movement_a", "movement_b"])
        pairs = pairs.sort_values(["conflict_type", "movement_a", "movement_b"])
        for p in pairs.itertuples(index=False):
            placed = bool(p.pedestrian) and bool(p.crosswalk) and bool(p.turn)
            of = (PAIR_EXPOSURE if placed else "") if p.pedestrian else ENTERING
            keys.append(("pair", p.conflict_type, p.movement_a, p.movement_b, of, bool(p.pedestrian),
                         p.approach, p.turn, p.crosswalk))  # fmt: skip
    names = [*_KEY, "exposure_of", "pedestrian", "approach", "turn", "crosswalk"]
    return pd.DataFrame(keys, columns=names)


def _tally(study: StudyInput, group: pd.Series) -> tuple[int, float]:
    """``(conflicts, exposure)`` of one group in one study (NaN exposure where there is none to count)."""
    m, counts = study.movements, study.counts
    kind = group["group"]
    entering = float(vehicle_volumes(counts).sum())
    if kind == "all":
        return len(m), entering
    if kind == "type":
        return int((m["conflict_type"] == group["conflict_type"]).sum()), entering
    if kind == "crosswalks":
        return int((m["pedestrian"] & (m["crosswalk"] != "")).sum()), float(crossing_volumes(counts).sum())
    n = int(
        ((m["conflict_type"] == group["conflict_type"]) & (m["movement_a"] == group["movement_a"])
         & (m["movement_b"] == group["movement_b"])).sum()
    )  # fmt: skip
    if group["exposure_of"] == ENTERING:
        return n, entering
    if group["exposure_of"] == PAIR_EXPOSURE:
        return n, pair_exposure(counts, str(group["approach"]), str(group["turn"]), str(group["crosswalk"]))
    return n, math.nan


@dataclass(frozen=True)
class _Side:
    """A side of one group: its studies, conflicts, exposure (NaN where none applies), rate per 1,000 and its
    interval (:data:`SIDE_COLUMNS`)."""

    studies: int
    conflicts: int
    exposure: float
    per_1000: float
    low: float
    high: float

    @classmethod
    def of(cls, tallies: Sequence[tuple[int, float]], phi: float, level: float) -> _Side:
        """The side from its studies' ``(conflicts, exposure)``."""
        n = sum(t[0] for t in tallies)
        exposures = [t[1] for t in tallies if math.isfinite(t[1])]
        exposure = float(sum(exposures)) if exposures else math.nan
        return cls(len(tallies), n, exposure, *rate_interval(n, exposure, dispersion=phi, level=level))

    def row(self) -> tuple[object, ...]:
        return self.studies, self.conflicts, self.exposure, self.per_1000, self.low, self.high


def _note(exposure_of: str, b: _Side, a: _Side) -> str:
    """Why a row's comparison is not (wholly) given; "" when it is."""
    if exposure_of == "":
        return OFF_CROSSWALKS
    if not _positive(b.exposure):
        return NO_EXPOSURE.format(side="before")
    if not _positive(a.exposure):
        return NO_EXPOSURE.format(side="after")
    if b.conflicts == 0:
        return NOTHING if a.conflicts == 0 else NONE_BEFORE
    return ""


def compare(before: Sequence[StudyInput], after: Sequence[StudyInput], *, level: float = 1 - ALPHA) -> pd.DataFrame:
    """The before / after table (:data:`COMPARE_COLUMNS`; module docstring), one row per group of either
    side's studies: each side's studies, conflicts, exposure (NaN where none applies), rate per 1,000 and its
    interval; the ratio after / before with its interval, the change in percent, the two-sided p-value,
    ``significant`` (at :data:`ALPHA`), ``φ`` and a note. A side with no study has zero conflicts and no
    exposure in every group."""
    groups = _groups([*before, *after])
    rows: list[tuple[object, ...]] = []
    for _, g in groups.iterrows():
        tb = [_tally(s, g) for s in before]
        ta = [_tally(s, g) for s in after]
        phi, df = dispersion([tb, ta])
        side_level = t_level(level, df if phi > 1.0 else 0)
        b, a = _Side.of(tb, phi, side_level), _Side.of(ta, phi, side_level)
        test = rate_ratio_test(b.conflicts, b.exposure, a.conflicts, a.exposure, dispersion=phi, df=df, level=level)
        rows.append((*(g[k] for k in _KEY), g["exposure_of"], *b.row(), *a.row(), test.ratio, test.low, test.high,
                     test.change_pct, test.p_value, test.significant, test.dispersion,
                     _note(str(g["exposure_of"]), b, a)))  # fmt: skip
    table = pd.DataFrame(rows, columns=list(COMPARE_COLUMNS))
    ints = {f"{s}_{c}": np.int64 for s in ("before", "after") for c in ("studies", "conflicts")}
    text = (*_KEY, "exposure_of", "significant", "note")
    floats = {c: float for c in COMPARE_COLUMNS if c not in ints and c not in text}
    return table.astype({**ints, **floats, "significant": bool})


__all__ = [
    "ALPHA",
    "COMPARE_COLUMNS",
    "GROUP_KINDS",
    "RatioTest",
    "StudyInput",
    "binomial_tails",
    "clopper_pearson",
    "compare",
    "dispersion",
    "pair_exposure",
    "poisson_interval",
    "rate_interval",
    "rate_ratio_test",
]
