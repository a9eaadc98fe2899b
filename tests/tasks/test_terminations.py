"""Terminations: which states are crashes, which are time-outs, and the counts of both."""

from __future__ import annotations

import math

import pytest
import torch

from deimos.tasks.terminations import EpisodeEndCounts, Terminations
from deimos.tasks.terrain import make_terrain


def _state(n: int) -> dict[str, torch.Tensor]:
    gravity = torch.zeros(n, 3)
    gravity[:, 2] = -1.0
    return {"crash_contact": torch.zeros(n, dtype=torch.bool), "projected_gravity": gravity,
            "base_pos": torch.zeros(n, 3)}


def _tilted(deg: float) -> list[float]:
    return [math.sin(math.radians(deg)), 0.0, -math.cos(math.radians(deg))]


def test_map_bounds_are_one_metre_inside_the_heightfield() -> None:
    terrain = make_terrain("flat")
    term = Terminations(terrain, 60.0, torch.device("cpu"))
    nx, ny = terrain.heights.shape
    hs, (ox, oy) = terrain.horizontal_scale, terrain.origin
    assert term.map_low.tolist() == pytest.approx([ox + 1.0, oy + 1.0])
    assert term.map_high.tolist() == pytest.approx([ox + (nx - 1) * hs - 1.0,
                                                    oy + (ny - 1) * hs - 1.0])


def test_crashes_and_time_outs_of_hand_made_states() -> None:
    terrain = make_terrain("flat")
    term = Terminations(terrain, 60.0, torch.device("cpu"))
    st = _state(7)
    centre = (term.map_low + term.map_high) / 2
    st["base_pos"][:, :2] = centre
    st["crash_contact"][0] = True                          # a link touches the ground
    st["projected_gravity"][1] = torch.tensor(_tilted(70.0))  # past 60 degrees
    st["projected_gravity"][2] = torch.tensor(_tilted(50.0))  # within 60 degrees
    st["base_pos"][3, 0] = term.map_high[0] + 0.1           # off the map
    st["crash_contact"][5] = True                          # crashed on its last step
    st["base_pos"][6, 1] = term.map_low[1] - 0.1
    length = torch.tensor([0, 0, 0, 0, 100, 100, 0])
    crashed, timed_out = term(st, length, 100)
    assert crashed.tolist() == [True, True, False, False, False, True, False]
    assert timed_out.tolist() == [False, False, False, True, True, False, True]


def test_episode_end_counts_give_rates_since_the_last_call() -> None:
    counts = EpisodeEndCounts()
    assert counts.statistics() == {}
    counts.record(torch.tensor([True, False, False, False]),
                  torch.tensor([True, True, False, False]))
    counts.record(torch.tensor([True, True, False, False]),
                  torch.tensor([True, True, True, False]))
    stats = counts.statistics()
    assert stats == {"train/crashes_per_1k_steps": pytest.approx(1000 * 3 / 8),
                     "train/crash_share": pytest.approx(3 / 5)}
    assert set(stats) == set(EpisodeEndCounts.NAMES)
    counts.record(torch.zeros(4, dtype=torch.bool), torch.zeros(4, dtype=torch.bool))
    assert counts.statistics() == {"train/crashes_per_1k_steps": 0.0}
    assert counts.total_crashes == 3
