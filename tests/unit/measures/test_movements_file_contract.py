"""The movements file carries the contract's names (design.md): entry, exit, turn, path, width_m."""

from __future__ import annotations

import numpy as np

from core.measures import MovementPath, SiteMovements, movements_from_json, movements_to_json


def _left_turn() -> MovementPath:
    """Northbound, then a quarter circle to the left: it leaves travelling west."""
    a = np.linspace(0.0, np.pi / 2, 15)
    arc = np.column_stack([-10.0 + 10.0 * np.cos(a), -20.0 + 10.0 * np.sin(a) + 20.0])
    approach = np.column_stack([np.zeros(10), np.linspace(-10.0, -1.0, 10)])
    return MovementPath("Main St NB left", "NB left", np.vstack([approach, arc]), 3.2, 7)


def test_a_written_movement_has_the_contract_s_entry_exit_turn_and_path() -> None:
    data = movements_to_json(SiteMovements((_left_turn(),), np.array([0], np.int64)), ["12"])
    (movement,) = data["movements"]
    assert {k: movement[k] for k in ("name", "entry", "exit", "turn", "width_m")} == {
        "name": "Main St NB left", "entry": "NB", "exit": "WB", "turn": "left", "width_m": 3.2,
    }  # fmt: skip
    assert np.allclose(movement["path"], np.round(_left_turn().centreline, 2))
    assert data["tracks"] == {"12": "Main St NB left"}
    (back,), _ = movements_from_json(data)
    assert (back.name, back.label, back.n_tracks) == ("Main St NB left", "NB left", 7)


def test_a_hand_written_movement_with_only_the_contract_s_keys_reads() -> None:
    path_xy = [[-30.0, -5.0], [-10.0, -5.0], [-5.0, -10.0]]
    movement = {"name": "EB right", "entry": "EB", "exit": "SB", "turn": "right", "path": path_xy, "width_m": 3.0}
    data = {"version": 1, "movements": [movement]}
    (path,), tracks = movements_from_json(data)
    assert (path.name, path.label, path.width_m, path.n_tracks, tracks) == ("EB right", "EB right", 3.0, 0, {})
