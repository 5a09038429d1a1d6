"""``manage.py crossings``: the crossings file from a trajectories file and a site file (real files)."""

from __future__ import annotations

import json
from io import StringIO
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from django.core.management import call_command
from django.core.management.base import CommandError

from simulation.layout import default_layout


def _walk(track_id: int, a: tuple[float, float], b: tuple[float, float], t0: float = 0.0) -> pd.DataFrame:
    """A pedestrian walking from ``a`` to ``b`` at 1.4 m/s, rows every 0.1 s."""
    d = np.subtract(b, a)
    n = round(float(np.hypot(*d)) / 0.14)
    u = np.arange(n + 1) / n
    return pd.DataFrame({"track_id": track_id, "class": "person", "t": t0 + u * n * 0.1, "x": a[0] + u * d[0],
                         "y": a[1] + u * d[1]})  # fmt: skip


def _files(tmp_path: Path, crosswalk_name: str = "Crosswalk West") -> tuple[Path, Path]:
    tracks, site = tmp_path / "tracks.csv", tmp_path / "site.json"
    parts = [_walk(1, (-12.0, -12.0), (-12.0, 12.0)), _walk(2, (-15.5, 10.0), (-15.5, -10.0), 5.0)]
    parts += [_walk(10 + k, (-25.0 + 0.4 * k, -10.0), (-25.0 + 0.4 * k, 10.0), 10.0 * k) for k in range(3)]
    parts.append(_walk(20, (-40.0, -9.0), (-9.5, -9.0)))  # along the sidewalk: no crossing
    pd.concat(parts, ignore_index=True).to_csv(tracks, index=False)
    zones = [dict(z) for z in default_layout().zones]
    for z in zones:
        if z["name"] == "Crosswalk West":
            z["name"] = crosswalk_name
    site.write_text(json.dumps({"name": "Test", "zones": zones}))
    return tracks, site


def test_crossings_writes_the_file_and_prints_the_hot_spots(tmp_path: Path) -> None:
    tracks, site = _files(tmp_path)
    out_csv, out = tmp_path / "crossings.csv", StringIO()
    call_command("crossings", "--trajectories", str(tracks), "--site", str(site), "--out", str(out_csv), stdout=out)
    table = pd.read_csv(out_csv, keep_default_na=False)
    assert list(table.columns)[:12] == ["track_id", "t_start", "t_end", "kind", "crosswalk", "direction", "wait_s",
                                        "speed", "x_start", "y_start", "x_end", "y_end"]  # fmt: skip
    got = table.sort_values("track_id")[["track_id", "kind", "crosswalk", "direction"]].values.tolist()
    assert got == [[1, "crosswalk", "Crosswalk West", "NB"], [2, "near", "Crosswalk West", "SB"],
                   [10, "away", "", "NB"], [11, "away", "", "NB"], [12, "away", "", "NB"]]  # fmt: skip
    text = out.getvalue()
    assert "5 crossings (1 on a crosswalk, 1 near one, 3 away)" in text
    assert "hot spot 1: 3 crossings from (-24.6, -6.9) to (-24.6, 6.9) m" in text


def test_crossings_writes_hostile_names_as_text(tmp_path: Path) -> None:
    tracks, site = _files(tmp_path, crosswalk_name="=cmd|' /C calc'!A0")
    out_csv = tmp_path / "crossings.csv"
    call_command("crossings", "--trajectories", str(tracks), "--site", str(site), "--out", str(out_csv),
                 stdout=StringIO())  # fmt: skip
    names = set(pd.read_csv(out_csv, keep_default_na=False)["crosswalk"])
    assert "'=cmd|' /C calc'!A0" in names


def test_crossings_refuses_a_site_without_crosswalks_and_a_bad_file(tmp_path: Path) -> None:
    tracks, site = _files(tmp_path)
    bare = tmp_path / "bare.json"
    bare.write_text(json.dumps({"name": "Bare", "zones": []}))
    with pytest.raises(CommandError, match="no crosswalk zone"):
        call_command("crossings", "--trajectories", str(tracks), "--site", str(bare), "--out", str(tmp_path / "c.csv"))
    broken = tmp_path / "broken.csv"
    broken.write_text("track_id,class\n1,person\n")
    with pytest.raises(CommandError):
        call_command("crossings", "--trajectories", str(broken), "--site", str(site), "--out", str(tmp_path / "c.csv"))
