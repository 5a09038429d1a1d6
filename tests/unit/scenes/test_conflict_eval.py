"""Staged conflicts in the ground-truth harness, and conflicts found against conflicts staged.

The matching rules are checked on small hand-made tables; the staging on a simulation alone (no
cameras); one short scene goes through the whole chain (detections -> tracks -> conflicts).
"""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from core.fusion.detections import concat_tables, table_from_records
from core.fusion.mapping import mappings_from_site
from core.measures import ConflictSettings, find_conflicts, trajectories_from_frame, zones_from_site
from core.tracking.pipeline import run
from simulation.agents import simulate
from simulation.conflict_eval import ErrorStats, evaluate_conflicts, kind_of, match_conflicts
from simulation.generate import Scene, conflict_scenario, congested, generate_scene, truth_frame
from simulation.staging import ConflictStaging, keep_off_road

pytestmark = pytest.mark.slow  # generates and tracks harness scenes


def _conflicts(rows: list[tuple[int, int, float, float, float]]) -> pd.DataFrame:
    """Conflict rows ``(first_id, second_id, t_start, t_min_ttc, t_end)``."""
    return pd.DataFrame(rows, columns=["first_id", "second_id", "t_start", "t_min_ttc", "t_end"])


def _identities(pairs: dict[int, int], t: np.ndarray) -> pd.DataFrame:
    """Each track of ``pairs`` matched to its true id at every time of ``t``."""
    return pd.DataFrame(
        [{"track_id": k, "frame": i, "t": ti, "true_id": v} for k, v in pairs.items() for i, ti in enumerate(t)]
    )


def test_a_found_conflict_matches_the_true_one_of_the_same_pair_and_time_in_either_order() -> None:
    truth = _conflicts([(1, 2, 5.0, 5.5, 6.0), (1, 3, 5.0, 5.4, 6.0), (1, 2, 30.0, 30.5, 31.0)])
    found = _conflicts([(11, 10, 5.3, 5.8, 6.4), (10, 12, 18.0, 18.2, 18.5), (10, 11, 40.0, 40.2, 40.5)])
    ident = _identities({10: 1, 11: 2, 12: 3}, np.arange(0.0, 45.0, 0.5))
    matches, pairs = match_conflicts(found, truth, ident)
    assert matches == [(0, 0)]  # the 18 s one is of pair (1, 3) at the wrong time; 40 s is 9 s late
    assert pairs == [(2, 1), (1, 3), (1, 2)]


def test_a_track_that_changes_identity_is_given_the_true_id_it_has_most_often_in_the_period() -> None:
    t = np.arange(0.0, 10.0, 0.1)
    ident = pd.concat([_identities({10: 1, 11: 2}, t[t < 4.0]), _identities({10: 7, 11: 2}, t[t >= 4.0])])
    truth = _conflicts([(7, 2, 6.0, 6.5, 7.0)])
    matches, _ = match_conflicts(_conflicts([(10, 11, 5.5, 6.4, 7.2)]), truth, ident)
    assert matches == [(0, 0)]
    matches, _ = match_conflicts(_conflicts([(10, 11, 1.0, 1.5, 2.0)]), _conflicts([(7, 2, 1.0, 1.5, 2.0)]), ident)
    assert matches == []


def test_each_true_conflict_is_matched_once_to_the_nearest_found_one() -> None:
    truth = _conflicts([(1, 2, 5.0, 5.5, 6.0)])
    found = _conflicts([(10, 11, 4.0, 4.2, 5.2), (10, 11, 5.2, 5.6, 6.1)])
    matches, _ = match_conflicts(found, truth, _identities({10: 1, 11: 2}, np.arange(0.0, 10.0, 0.1)))
    assert matches == [(1, 0)]


@pytest.mark.parametrize(
    ("a", "b", "kind"),
    [
        ("person", "car", "pedestrian"),
        ("bus", "car", "vehicle-vehicle"),
        ("bicycle", "truck", "cyclist"),
        ("car", "person", "pedestrian"),
    ],
)
def test_conflict_kinds_follow_the_classes(a: str, b: str, kind: str) -> None:
    assert kind_of(a, b) == kind


def test_error_statistics_ignore_undefined_values_and_the_empty_case_is_nan() -> None:
    st = ErrorStats.of(np.array([0.1, -0.3, np.nan]))
    assert st.n == 2
    assert st.mae == pytest.approx(0.2)
    assert st.max_abs == pytest.approx(0.3)
    assert st.bias == pytest.approx(-0.1)
    assert ErrorStats.of(np.zeros(0)).n == 0
    assert np.isnan(ErrorStats.of(np.zeros(0)).mae)


def test_pedestrians_walking_along_a_road_are_kept_on_the_kerb_and_crossing_ones_are_not() -> None:
    steps = np.arange(3)
    along = (steps, np.array([[-20.0, 6.5], [-19.0, 6.6], [-18.0, -6.9]]), np.zeros(3), np.ones(3))
    across = (steps, np.array([[-12.0, -3.0], [-12.0, 0.0], [-12.0, 3.0]]), np.full(3, np.pi / 2), np.ones(3))
    np.testing.assert_allclose(np.abs(keep_off_road(along)[1][:, 1]), 7.4)
    np.testing.assert_array_equal(keep_off_road(across)[1], across[1])


@pytest.fixture(scope="module")
def staged_truth() -> tuple[pd.DataFrame, pd.DataFrame]:
    """45 s of the conflict scenario, simulated only (no cameras): truth conflicts and design log."""
    cfg = conflict_scenario(seed=5, duration_s=45.0, staged_conflicts=4)
    staging = ConflictStaging(cfg.seed, pedestrian_events=4)
    pop = simulate(
        np.random.default_rng(cfg.seed),
        duration_s=45.0,
        vehicle_rate_per_lane=cfg.vehicle_rate_per_lane,
        cyclist_share=cfg.cyclist_share,
        pedestrian_rate=cfg.pedestrian_rate,
        group_mean=cfg.group_mean,
        staging=staging,
    )
    table = find_conflicts(trajectories_from_frame(truth_frame(pop)))
    cands = table.reclassify(ttc_conflict_s=3.0).conflicts
    return cands, staging.events()


def test_staged_pedestrian_near_misses_are_in_the_truth_with_the_designed_ttc(staged_truth) -> None:  # type: ignore[no-untyped-def]
    cands, events = staged_truth
    peds = events[(events["kind"] == "pedestrian") & (events["t"] >= 0)]
    assert len(peds) >= 3
    for e in peds.itertuples():
        same = cands[
            ((cands["first_id"] == e.first_id) & (cands["second_id"] == e.second_id))
            | ((cands["first_id"] == e.second_id) & (cands["second_id"] == e.first_id))
        ]
        assert len(same) >= 1, e
        assert 0.6 - 0.2 <= e.design_s <= 1.8
        assert abs(float(same["ttc"].min()) - e.design_s) <= 0.15  # the pedestrian stopped in time
        assert float(same["ttc"].min()) > 0.0  # and never touched the vehicle


def test_courteous_background_has_far_fewer_collisions_than_the_plain_simulation() -> None:
    def collisions(staging: ConflictStaging | None) -> int:
        pop = simulate(
            np.random.default_rng(3),
            duration_s=40.0,
            vehicle_rate_per_lane=0.14,
            pedestrian_rate=0.45,
            group_mean=2.0,
            staging=staging,
        )
        # Collisions (TTC 0) are overlaps, listed apart from the conflicts, with the calls within 0.1 s of contact.
        overlaps = find_conflicts(trajectories_from_frame(truth_frame(pop))).overlaps
        assert (overlaps["ttc"] <= ConflictSettings().contact_ttc_s).all()
        return int((overlaps["ttc"] == 0.0).sum())

    plain = collisions(None)
    assert plain >= 5  # the plain generator drives through people and through left-turners
    assert (
        collisions(ConflictStaging(3, pedestrian_events=0, late_braker_share=0.0, aggressive_turn_share=0.0))
        <= plain / 3
    )


def test_without_staging_the_scene_has_no_staged_log_and_the_plain_config_is_unchanged() -> None:
    cfg = congested(seed=11, duration_s=2.0)
    assert cfg.staged_conflicts == 0
    assert generate_scene(cfg).staged.empty


@pytest.fixture(scope="module")
def scene() -> Scene:
    return generate_scene(conflict_scenario(seed=21, duration_s=40.0, staged_conflicts=4))


def test_conflicts_found_on_tracks_match_the_true_ones_within_bounds(scene: Scene) -> None:
    table = concat_tables(
        [table_from_records(list(scene.records(r.name)), source=f"{r.name}.jsonl", camera=r.name) for r in scene.rigs]
    )
    res = run(table, mappings_from_site(scene.site))
    rep = evaluate_conflicts(scene.truth, res.trajectories, scene.site, scene.layout.study_area, staged=scene.staged)
    assert rep.n_true >= 3
    assert rep.n_found >= 1
    assert rep.recall >= 0.6
    assert rep.precision >= 0.1  # low: standing vehicles' headings (docs/measures.md, "Against staged conflicts")
    ped = rep.ttc_error["pedestrian"]
    assert ped.n >= 2
    assert ped.mae <= 0.3
    assert int(rep.severity.to_numpy().sum()) >= rep.n_true  # every true conflict is in the confusion table
    assert set(rep.staged["kind"]) >= {"pedestrian"}
    assert zones_from_site(scene.site)  # the site carries the zones the conflicts were typed with
