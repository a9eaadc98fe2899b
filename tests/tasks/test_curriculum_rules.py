"""Task v2's curriculum switches with hand-made walks: time-outs that keep their level, crashes
that demote, and the random-level share."""

from __future__ import annotations

import pytest
import torch

from deimos.tasks.curriculum import TerrainCurriculum
from deimos.tasks.terrain import Terrain, make_terrain

CPU = torch.device("cpu")


@pytest.fixture(scope="module")
def curriculum_map() -> Terrain:
    return make_terrain("curriculum", seed=0)  # 10 levels x 6 types, 8 m tiles


def build(terrain: Terrain, num_envs: int, *, demote_on_timeout: bool = False,
          random_share: float = 0.0, seed: int = 0) -> TerrainCurriculum:
    return TerrainCurriculum(terrain, num_envs, True, 5, torch.Generator().manual_seed(seed), CPU,
                             demote_on_timeout=demote_on_timeout, random_share=random_share)


def walk(cur: TerrainCurriculum, speed_along: list[float], commanded: list[float],
         seconds: float) -> None:
    """Hand-made walks: each env walks ``speed_along`` m/s along commands of ``commanded`` m/s."""
    n = len(speed_along)
    commands = torch.zeros(n, 3)
    commands[:, 0] = torch.tensor(commanded)
    vel = torch.zeros(n, 3)
    vel[:, 0] = torch.tensor(speed_along)
    for _ in range(round(seconds / 0.02)):
        cur.record_walk(commands, vel, 0.02)


def test_walked_time_outs_promote_and_stands_keep_their_level(curriculum_map: Terrain) -> None:
    cur = build(curriculum_map, 4)
    cur.levels[:] = 3
    # 20 s episodes that timed out (half a tile is 4 m):
    # 0 walked 0.5 m/s of 0.5 commanded: 10 m, up;
    # 1 stood against 0.8 m/s: 0 of 16 m, v1 demotes it, v2 keeps it;
    # 2 walked 0.3 of 0.5: 6 m, up;
    # 3 walked 0.15 of 0.5: 3 m, under half of its 10 m, v1 demotes it, v2 keeps it.
    walk(cur, [0.5, 0.0, 0.3, 0.15], [0.5, 0.8, 0.5, 0.5], 20.0)
    cur.update(torch.arange(4), crashed=torch.zeros(4, dtype=torch.bool))
    assert cur.levels.tolist() == [4, 3, 4, 3]


def test_v1_demotes_the_same_stands(curriculum_map: Terrain) -> None:
    cur = build(curriculum_map, 4, demote_on_timeout=True)
    cur.levels[:] = 3
    walk(cur, [0.5, 0.0, 0.3, 0.15], [0.5, 0.8, 0.5, 0.5], 20.0)
    cur.update(torch.arange(4), crashed=torch.zeros(4, dtype=torch.bool))
    assert cur.levels.tolist() == [4, 2, 4, 2]


def test_a_crash_after_standing_demotes_and_one_after_walking_does_not(
        curriculum_map: Terrain) -> None:
    cur = build(curriculum_map, 3)
    cur.levels[:] = 5
    # 4 s each, then a crash: 0 stood (0 of 2.4 m commanded): down; 1 walked 0.5 of 0.6 m/s
    # (2 m of 2.4, over half): stays; 2 had walked 7 m before it crashed: up.
    walk(cur, [0.0, 0.5, 1.0], [0.6, 0.6, 1.0], 4.0)
    cur.progress[2] = 7.0
    cur.update(torch.arange(3), crashed=torch.ones(3, dtype=torch.bool))
    assert cur.levels.tolist() == [4, 5, 6]


def test_the_random_share_respawns_on_uniform_levels(curriculum_map: Terrain) -> None:
    cur = build(curriculum_map, 1000, random_share=0.25)
    assert cur.random_envs.sum() == 250 and bool(cur.random_envs[750:].all())
    first = cur.levels.clone()
    # The ruled envs start on 0..5 (max_init_level); the random ones anywhere in 0..9.
    assert int(first[:750].max()) == 5 and int(first[750:].max()) == 9
    cur.progress[:] = 0.0
    cur.commanded_distance[:] = 0.0  # nobody walked or was asked to: ruled envs stay
    cur.update(torch.arange(1000), crashed=torch.zeros(1000, dtype=torch.bool))
    assert torch.equal(cur.levels[:750], first[:750])
    random_levels = cur.levels[750:]
    counts = torch.bincount(random_levels, minlength=10)
    assert bool((counts > 0).all()), "250 uniform draws over 10 levels reach every level"
    assert not torch.equal(random_levels, first[750:])
    assert float(random_levels.float().mean()) == pytest.approx(4.5, abs=0.6)
    torch.testing.assert_close(cur.origins, cur.tile_centres[cur.levels, cur.types])


def test_no_random_share_on_a_fixed_preset() -> None:
    cur = TerrainCurriculum(make_terrain("medium", seed=0), 20, False, 5,
                            torch.Generator().manual_seed(0), CPU, random_share=0.5)
    assert not bool(cur.random_envs.any())
