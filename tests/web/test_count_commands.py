"""``manage.py movements`` and ``manage.py counts``: the movements and counts files from a trajectories file."""

from __future__ import annotations

import json
from io import StringIO
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from django.core.management import call_command
from django.core.management.base import CommandError

from tests.unit.measures.scenes import CAR, PED, straight, ticks

EB = [[-40.0, -7.0], [-14.5, -7.0], [-14.5, 0.0], [-40.0, 0.0]]
WEST = [[-13.5, -7.0], [-10.5, -7.0], [-10.5, 7.0], [-13.5, 7.0]]


def _files(tmp_path: Path, approach_name: str = "EB") -> tuple[Path, Path]:
    """Five cars driving east through the stop line (x = -14.5) 10 s apart, one pedestrian crossing north."""
    rng = np.random.default_rng(3)
    parts = []
    for k in range(5):
        car = straight(k + 1, "car", at=(-30.0, -1.75), velocity=(10.0, 0.0), t=ticks(10 * k, 10 * k + 5), size=CAR,
                       t_ref=10 * k)  # fmt: skip
        parts.append(car.assign(y=car["y"] + rng.normal(0, 0.05, len(car))))
    parts.append(straight(9, "person", at=(-12.0, -9.0), velocity=(0.0, 1.5), t=ticks(20, 32), size=PED, t_ref=20))
    tracks, site = tmp_path / "tracks.csv", tmp_path / "site.json"
    pd.concat(parts, ignore_index=True).to_csv(tracks, index=False)
    zones = [{"name": approach_name, "kind": "approach", "polygon": EB},
             {"name": "Crosswalk West", "kind": "crosswalk", "polygon": WEST}]  # fmt: skip
    site.write_text(json.dumps({"name": "Test", "zones": zones}))
    return tracks, site


def test_movements_then_counts_from_the_movements_file(tmp_path: Path) -> None:
    tracks, site = _files(tmp_path)
    movements, counts = tmp_path / "movements.json", tmp_path / "counts.csv"
    out = StringIO()
    call_command("movements", "--trajectories", str(tracks), "--site", str(site), "--out", str(movements), stdout=out)
    (movement,) = json.loads(movements.read_text())["movements"]
    assert (movement["name"], movement["entry"], movement["exit"], movement["turn"]) == ("EB through", "EB", "EB",
                                                                                         "through")  # fmt: skip
    assert "1 movements (EB through); 5 tracks on them" in out.getvalue()
    out = StringIO()
    call_command("counts", "--trajectories", str(tracks), "--site", str(site), "--movements", str(movements),
                 "--interval", "30", "--out", str(counts), stdout=out)  # fmt: skip
    table = pd.read_csv(counts, keep_default_na=False)
    assert list(table.columns) == ["interval_start", "interval_s", "approach", "movement", "class", "count"]
    got = table[table["count"] > 0][["interval_start", "approach", "movement", "count"]].values.tolist()
    assert got == [[0.0, "EB", "through", 3], [0.0, "", "crosswalk:Crosswalk West:NB", 1], [30.0, "EB", "through", 2]]
    assert "5 vehicles and cyclists counted (0 unassigned" in out.getvalue()
    assert "less than an hour: no peak hour" in out.getvalue()


def test_counts_learns_the_movements_without_a_file_and_writes_iso_times_and_safe_names(tmp_path: Path) -> None:
    hostile = "=cmd|' /C calc'!A0"
    tracks, site = _files(tmp_path, approach_name=hostile)
    counts = tmp_path / "counts.csv"
    call_command("counts", "--trajectories", str(tracks), "--site", str(site), "--start", "2026-03-02T07:00:00",
                 "--out", str(counts), stdout=StringIO())  # fmt: skip
    table = pd.read_csv(counts, keep_default_na=False)
    vehicles = table[table["movement"] == "through"]
    assert vehicles[["interval_start", "approach", "count"]].values.tolist() == [
        ["2026-03-02T07:00:00", "'" + hostile, 5]
    ]


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--interval", "0"], "--interval must be a positive number"),
        (["--start", "yesterday"], "is not an ISO time"),
        (["--movements", "MISSING"], "Cannot read"),
    ],
)
def test_counts_refuses_bad_options_with_a_message(tmp_path: Path, extra: list[str], message: str) -> None:
    tracks, site = _files(tmp_path)
    extra = [str(tmp_path / "missing.json") if e == "MISSING" else e for e in extra]
    with pytest.raises(CommandError, match=message):
        call_command("counts", "--trajectories", str(tracks), "--site", str(site), "--out", str(tmp_path / "c.csv"),
                     *extra)  # fmt: skip
