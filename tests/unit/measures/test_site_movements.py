"""A site's movements across its studies: learned from all of them, renamed names kept, applied to a study."""

from __future__ import annotations

import numpy as np
import pandas as pd

from core.measures import assign_movements, carry_names, learn_from_studies, trajectories_from_frame
from core.measures.movements import MovementPath
from core.measures.site_movements import pool_studies

from .scenes import CAR, straight, ticks


def _eastbound(first_id: int, n: int, y: float = 0.0, seed: int = 0) -> pd.DataFrame:
    """``n`` cars driving east along ``y`` at 10 m/s, 3 m apart at the start, a little lateral noise."""
    rng = np.random.default_rng(seed)
    t = ticks(0, 6)
    parts = []
    for k in range(n):
        part = straight(first_id + k, "car", at=(-30.0 + 3 * k, y), velocity=(10.0, 0.0), t=t, size=CAR)
        parts.append(part.assign(y=part["y"] + rng.normal(0, 0.1, len(part))))
    return pd.concat(parts, ignore_index=True)


def _path(name: str, label: str, y: float) -> MovementPath:
    return MovementPath(name, label, np.column_stack([np.arange(-30.0, 31.0, 1.0), np.full(61, y)]), 2.0, 5)


def test_two_studies_too_small_alone_give_the_movement_together() -> None:
    one, other = _eastbound(1, 2, seed=1), _eastbound(1, 2, seed=2)  # two cars each: a movement needs three
    assert learn_from_studies([one]) == ()
    paths = learn_from_studies([one, other])
    assert [p.label for p in paths] == ["EB through"]
    assert paths[0].n_tracks == 4
    assert abs(float(np.median(paths[0].centreline[:, 1]))) < 0.2


def test_pooled_track_ids_stay_distinct_and_no_study_gives_nothing() -> None:
    pooled = pool_studies([_eastbound(1, 2), _eastbound(1, 2)])
    assert sorted(pooled["track_id"].unique()) == ["0:1", "0:2", "1:1", "1:2"]
    assert learn_from_studies([]) == ()
    assert pool_studies([]).empty


def test_a_study_s_tracks_are_put_on_the_site_s_movements() -> None:
    site = (_path("Main St EB", "EB through", 0.0), _path("EB through, lane 2", "EB through", 3.5))
    study = pd.concat(
        [
            _eastbound(1, 1, y=0.0),
            _eastbound(2, 1, y=3.5),
            _eastbound(3, 1, y=12.0),  # far from both lanes: on none
            straight(4, "person", at=(0.0, -5.0), velocity=(0.0, 1.4), t=ticks(0, 6), size=(0.6, 0.6)),
        ],
        ignore_index=True,
    )
    traj = trajectories_from_frame(study)
    on = assign_movements(traj, site)
    names = {int(k): (site[i].name if i >= 0 else None) for k, i in zip(traj.track_ids, on.track_path, strict=True)}
    assert names == {1: "Main St EB", 2: "EB through, lane 2", 3: None, 4: None}
    assert assign_movements(traj, ()).track_path.tolist() == [-1, -1, -1, -1]


def test_re_learned_paths_keep_the_engineer_s_names_and_new_ones_stay_unique() -> None:
    old = (_path("Main St EB", "EB through", 0.0), _path("EB left", "EB left", 0.0))
    new = (
        _path("EB through, lane 1", "EB through", 0.4),  # the same lane, learned again: keeps its name
        _path("EB through, lane 2", "EB through", 3.5),  # a new lane: its learned name
        _path("Main St EB", "WB through", -3.5),  # a learned name the engineer's now holds: a suffix
    )
    got = carry_names(old, new)
    assert [p.name for p in got] == ["Main St EB", "EB through, lane 2", "Main St EB (2)"]
    np.testing.assert_allclose(got[0].centreline, new[0].centreline)  # the geometry is the new one
    assert carry_names((), new) == new


def test_a_movements_file_reads_back_its_paths_and_a_bad_one_says_what_it_is(tmp_path) -> None:
    import json

    import pytest

    from core.measures import MovementsFileError, SiteMovements, movements_to_json, read_movements_file

    site = (_path("Main St EB", "EB through", 0.0),)
    good = tmp_path / "movements.json"
    good.write_text(json.dumps(movements_to_json(SiteMovements(site, np.zeros(0, np.int64)), [])))
    (back,) = read_movements_file(good)
    assert back.name == "Main St EB"
    np.testing.assert_allclose(back.centreline, site[0].centreline)
    for text, words in (("not json", "is not JSON"), ('{"version": 9}', "not a movements file")):
        bad = tmp_path / "bad.json"
        bad.write_text(text)
        with pytest.raises(MovementsFileError, match=words) as exc:
            read_movements_file(bad)
        assert exc.value.code == "movements_file"
    with pytest.raises(MovementsFileError, match="Cannot read"):
        read_movements_file(tmp_path / "missing.json")
