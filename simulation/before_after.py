"""Does the before / after comparison (:mod:`core.measures.before_after`) find a known change, and only then?

    python -m simulation before-after                          # Poisson draws: 2,000 seeds, seconds
    python -m simulation before-after --scene-seeds 1 2 3 4 5  # also harness scenes (about 2 min each)
    python -m simulation before-after --scene-seeds 1 2 3 4 5 --pooled  # and the seeds' studies pooled

Two checks, both reported as the share of seeds whose comparison is significant at 5 %:

* **Poisson draws** (:func:`poisson_check`): each study's conflicts are drawn from a known Poisson rate per
  1,000 entering vehicles over a known exposure (default 20 per 1,000 over 3,000 vehicles before, 3,300
  after: traffic grew by a tenth), the after side at the rate times ``change`` (default 0.5, halved) or at the
  same rate; a thousand seeds take seconds, which is what it takes to measure a false-alarm rate near 5 % (a
  handful of scenes cannot). With ``studies`` per side above one and ``variation`` above 0, each study's rate
  is the rate times a gamma draw of mean 1 and that squared coefficient of variation (negative-binomial
  counts: days differ more than Poisson says), and the check is run with the dispersion estimate and without
  it (Poisson assumed), to show what the estimate is for.
* **Harness scenes** (:func:`scene_check`): studies of the ground-truth generator's intersection
  (:func:`.generate.conflict_scenario`: congested, courteous traffic, one staged pedestrian near-miss per 12 s
  and the staged rear-end and left-turn mistakes), each seed one study "before" with the staged pedestrian
  near-misses and one "after" with half as many (the known change: a treatment that halves the pedestrians
  stepping out in front of a vehicle), on a new draw of the traffic. The conflicts are the conflict pipeline's
  (:func:`core.measures.find_conflicts`) and the counts the counting's (:func:`core.measures.counts.count_study`)
  on the **true** trajectories, with the true movements: the scenes are simulated but not filmed, detected or
  tracked (that takes minutes a scene and is measured by ``python -m simulation conflicts`` / ``counts``; what
  is checked here is the statistics). The same-rate comparisons are the "before" studies of consecutive seeds
  (same design, different traffic). The staged near-misses are a fixed number per study, not Poisson, so the
  scenes' false alarms can only be fewer than the draws'.
* **Pooled** (``--pooled``, :func:`pooled_tables`): the same studies (none simulated again) compared as two
  groups of several studies through the same :func:`.compare`: every seed's "before" study against every
  seed's "after" study, and for the same rate the "before" studies of alternate seeds (the 1st, 3rd, 5th, ...
  given against the 2nd, 4th, ...: two disjoint sets of the same design, each side as large as the seeds
  allow). Several studies a side, the quasi-Poisson dispersion ``φ`` is estimated from the studies' counts
  and the test referred to Student's t (:mod:`core.measures.before_after`); the rows show ``φ``. The pooled
  same-rate sides reuse the pooled "before" studies, so the two pooled comparisons are not independent.
"""

from __future__ import annotations

import argparse
import itertools
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd

from core.measures import find_conflicts, trajectories_from_frame, zones_from_site
from core.measures.before_after import StudyInput, compare, dispersion, rate_ratio_test
from core.measures.counts import count_study
from core.measures.exposure import conflict_movements

from .counts_eval import true_movements
from .generate import conflict_scenario, scene_population, truth_frame
from .layout import default_layout


@dataclass(frozen=True)
class DrawResult:
    """How often the comparison was significant over ``seeds`` draws: with the rate changed by ``change``
    (``detected``) and unchanged (``false_alarms``); the ``poisson_*`` ones with ``φ = 1`` forced."""

    seeds: int
    change: float
    detected: int
    false_alarms: int
    poisson_detected: int
    poisson_false_alarms: int


def _draw_side(
    rng: np.random.Generator, rate_per_1000: float, exposure: float, studies: int, variation: float
) -> list[tuple[int, float]]:
    """``studies`` studies' ``(conflicts, exposure)``, each of ``exposure / studies`` entering vehicles."""
    each = exposure / studies
    out = []
    for _ in range(studies):
        factor = rng.gamma(1.0 / variation, variation) if variation > 0 else 1.0
        out.append((int(rng.poisson(rate_per_1000 * factor * each / 1000.0)), each))
    return out


def _significant(before: list[tuple[int, float]], after: list[tuple[int, float]], *, poisson: bool) -> bool:
    phi, df = (1.0, 0) if poisson else dispersion([before, after])
    n1, e1 = sum(n for n, _ in before), sum(e for _, e in before)
    n2, e2 = sum(n for n, _ in after), sum(e for _, e in after)
    return rate_ratio_test(n1, e1, n2, e2, dispersion=phi, df=df).significant


def poisson_check(
    seeds: int = 2000,
    *,
    rate_per_1000: float = 20.0,
    exposure_before: float = 3000.0,
    exposure_after: float = 3300.0,
    change: float = 0.5,
    studies: int = 1,
    variation: float = 0.0,
) -> DrawResult:
    """The Poisson draws of the module docstring, seed by seed (seed ``k``: ``default_rng(k)``)."""
    counts = np.zeros(4, np.int64)
    for seed in range(seeds):
        rng = np.random.default_rng(seed)
        before = _draw_side(rng, rate_per_1000, exposure_before, studies, variation)
        changed = _draw_side(rng, rate_per_1000 * change, exposure_after, studies, variation)
        same = _draw_side(rng, rate_per_1000, exposure_after, studies, variation)
        counts += [
            _significant(before, changed, poisson=False),
            _significant(before, same, poisson=False),
            _significant(before, changed, poisson=True),
            _significant(before, same, poisson=True),
        ]
    return DrawResult(seeds, change, *(int(c) for c in counts))


def scene_study(seed: int, seconds: float, staged: int) -> StudyInput:
    """One harness study (module docstring): the scene of :func:`.generate.generate_scene` for
    ``conflict_scenario(seed, seconds, staged)``, not filmed; its conflicts and counts on the true
    trajectories."""
    population, _ = scene_population(conflict_scenario(seed=seed, duration_s=seconds, staged_conflicts=staged))
    layout = default_layout()
    zones = zones_from_site({"zones": list(layout.zones)})
    traj = trajectories_from_frame(truth_frame(population))
    movements = true_movements(traj)
    conflicts = find_conflicts(traj, zones=zones, movements=movements).conflicts
    counts = count_study(traj, zones, movements, span=(0.0, seconds)).table
    crosswalks = [z.name for z in zones if z.kind == "crosswalk"]
    return StudyInput(conflict_movements(conflicts, crosswalks=crosswalks), counts)


#: The groups the scene check reports: (group, conflict type) of :data:`core.measures.before_after.COMPARE_COLUMNS`.
SCENE_GROUPS = (("crosswalks", "pedestrian"), ("type", "pedestrian"), ("all", ""))


def _rows(table: pd.DataFrame, label: str, *, phi: bool = False) -> list[str]:
    """The markdown rows of :data:`SCENE_GROUPS` in a :func:`.compare` table; with ``phi`` a last column, the
    dispersion ``φ`` the counts were divided by (1: Poisson)."""
    lines = []
    keyed = table.set_index(["group", "conflict_type"])
    for key in SCENE_GROUPS:
        if key not in keyed.index:
            continue
        r = keyed.loc[key]
        r = r.iloc[0] if isinstance(r, pd.DataFrame) else r
        lines.append(
            f"| {label} | {key[0]} {key[1]} | {r['before_conflicts']} / {r['before_exposure']:,.0f} | "
            f"{r['after_conflicts']} / {r['after_exposure']:,.0f} | {r['ratio']:.2f} [{r['ratio_low']:.2f}, "
            f"{r['ratio_high']:.2f}] | {r['p_value']:.4f} | {'yes' if r['significant'] else 'no'} |"
            + (f" {r['dispersion']:.2f} |" if phi else "")
        )
    return lines


def alternate(seeds: Sequence[int]) -> tuple[list[int], list[int]]:
    """The pooled same-rate sides: the 1st, 3rd, 5th, ... seeds given and the 2nd, 4th, ... (the odd and the
    even seeds of ``1 2 3 ...``). By position, not by value, so that any list of two seeds or more splits
    into two sides of sizes differing by at most one."""
    return list(seeds[0::2]), list(seeds[1::2])


def pooled_tables(
    seeds: Sequence[int], before: Mapping[int, StudyInput], after: Mapping[int, StudyInput]
) -> dict[str, pd.DataFrame]:
    """The pooled comparisons (module docstring) of the per-seed studies: ``"changed"``, every seed's
    ``before`` against every seed's ``after``; ``"same"`` (with two seeds or more), the ``before`` studies of
    :func:`alternate`'s two sides. Each a :func:`.compare` table of several studies a side."""
    tables = {"changed": compare([before[s] for s in seeds], [after[s] for s in seeds])}
    first, second = alternate(seeds)
    if second:
        tables["same"] = compare([before[s] for s in first], [before[s] for s in second])
    return tables


def scene_check(
    seeds: Sequence[int], seconds: float = 600.0, *, pooled: bool = False
) -> tuple[list[str], dict[str, tuple[int, int]], list[str]]:
    """The harness scenes of the module docstring: the markdown rows of each per-seed comparison, per group
    ``"changed <group>"`` / ``"same <group>"`` → (significant, comparisons) (``"pooled changed <group>"`` /
    ``"pooled same <group>"`` too with ``pooled``), and with ``pooled`` the pooled comparisons' rows, with
    ``φ`` (else empty). Each scene is simulated once, the pooled comparisons reusing the per-seed studies."""
    staged = max(1, round(seconds / 12.0))
    before = {s: scene_study(s, seconds, staged) for s in seeds}
    after = {s: scene_study(s + 1000, seconds, staged // 2) for s in seeds}
    lines: list[str] = []
    pooled_lines: list[str] = []
    tally: dict[str, list[int]] = {}

    def add(kind: str, table: pd.DataFrame, label: str, out: list[str], *, phi: bool = False) -> None:
        out.extend(_rows(table, label, phi=phi))
        for g, t in SCENE_GROUPS:
            hit = table[(table["group"] == g) & (table["conflict_type"] == t)]
            entry = tally.setdefault(f"{kind} {g} {t}".strip(), [0, 0])
            entry[0] += int(hit["significant"].any())
            entry[1] += 1

    for s in seeds:
        add("changed", compare([before[s]], [after[s]]), f"seed {s}: staged {staged} → {staged // 2}", lines)
    for a, b in itertools.pairwise(seeds):
        add("same", compare([before[a]], [before[b]]), f"seeds {a} / {b}: staged {staged} both", lines)
    if pooled:
        tables = pooled_tables(seeds, before, after)
        label = f"seeds {' '.join(map(str, seeds))}: {len(seeds)} × staged {staged} → {len(seeds)} × {staged // 2}"
        add("pooled changed", tables["changed"], label, pooled_lines, phi=True)
        if "same" in tables:
            first, second = alternate(seeds)
            label = f"seeds {' '.join(map(str, first))} / {' '.join(map(str, second))}: staged {staged} all"
            add("pooled same", tables["same"], label, pooled_lines, phi=True)
    return lines, {k: (v[0], v[1]) for k, v in tally.items()}, pooled_lines


def main(argv: list[str]) -> None:
    """``python -m simulation before-after`` (module docstring)."""
    ap = argparse.ArgumentParser(
        prog="python -m simulation before-after", description="Before/after: a known change found, and no other."
    )
    ap.add_argument("--seeds", type=int, default=2000, help="Poisson draws (seeds 0..N-1)")
    ap.add_argument("--rate", type=float, default=20.0, help="conflicts per 1,000 entering vehicles before")
    ap.add_argument("--exposure", type=float, nargs=2, default=(3000.0, 3300.0), help="entering vehicles before, after")
    ap.add_argument("--change", type=float, default=0.5, help="the after rate / the before rate (0.5: halved)")
    ap.add_argument("--studies", type=int, default=1, help="studies per side (the exposure is shared among them)")
    ap.add_argument("--variation", type=float, default=0.0, help="squared CV of each study's rate (gamma; 0: Poisson)")
    ap.add_argument(
        "--scene-seeds", type=int, nargs="*", default=[], help="harness scenes (seed: before, +1000: after)"
    )
    ap.add_argument("--seconds", type=float, default=600.0, help="length of a harness study, s")
    ap.add_argument(
        "--pooled", action="store_true", help="with --scene-seeds: also every seed's studies as one group a side"
    )
    args = ap.parse_args(argv)
    if args.pooled and not args.scene_seeds:
        ap.error("--pooled compares the harness scenes' studies: give --scene-seeds")
    t0 = time.process_time()
    r = poisson_check(
        args.seeds, rate_per_1000=args.rate, exposure_before=args.exposure[0], exposure_after=args.exposure[1],
        change=args.change, studies=args.studies, variation=args.variation,
    )  # fmt: skip
    print(
        f"Poisson draws: {args.seeds} seeds, {args.rate:g} conflicts per 1,000 entering vehicles over "
        f"{args.exposure[0]:,.0f} before and {args.exposure[1]:,.0f} after, {args.studies} stud"
        f"{'y' if args.studies == 1 else 'ies'} a side, variation {args.variation:g}; "
        f"{time.process_time() - t0:.1f} s CPU\n"
    )
    print("| comparison | significant at 5 % (dispersion estimated) | (Poisson assumed) |")
    print("|---|---:|---:|")
    print(f"| rate × {args.change:g} (detected) | {r.detected / r.seeds:.3f} | {r.poisson_detected / r.seeds:.3f} |")
    print(f"| same rate (false alarms) | {r.false_alarms / r.seeds:.3f} | {r.poisson_false_alarms / r.seeds:.3f} |")
    if args.scene_seeds:
        t1 = time.process_time()
        lines, tally, pooled_lines = scene_check(args.scene_seeds, args.seconds, pooled=args.pooled)
        print(f"\nHarness scenes: {args.seconds:g} s each; {time.process_time() - t1:.0f} s CPU\n")
        print("| studies | group | before: conflicts / exposure | after | ratio [95 % CI] | p | significant |")
        print("|---|---|---:|---:|---|---:|---|")
        print("\n".join(lines))
        if pooled_lines:
            print("\nPooled (several studies a side: φ estimated; above 1, the test on Student's t)\n")
            print("| studies | group | before: conflicts / exposure | after | ratio [95 % CI] | p | significant | φ |")
            print("|---|---|---:|---:|---|---:|---|---:|")
            print("\n".join(pooled_lines))
        print("\n| comparison, group | significant / comparisons |\n|---|---:|")
        for key, (hits, n) in tally.items():
            print(f"| {key} | {hits} / {n} |")
