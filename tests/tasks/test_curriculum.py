"""TerrainCurriculum on real terrain maps: initial tiles, promotion rules, the walk, checkpoints."""

from __future__ import annotations

import pytest
import torch

from deimos.tasks.curriculum import TerrainCurriculum
from deimos.tasks.terrain import Terrain, make_terrain

CPU = torch.device("cpu")


@pytest.fixture(scope="module")
def curriculum_map() -> Terrain:
    return make_terrain("curriculum", seed=0)  # 10 levels x 6 types, 8 m tiles


@pytest.fixture(scope="module")
def medium_map() -> Terrain:
    return make_terrain("medium", seed=0)  # levels 4, 5, 6 x 6 types


def build(terrain: Terrain, num_envs: int, *, moves: bool = True, max_init_level: int = 5,
          seed: int = 0) -> TerrainCurriculum:
    return TerrainCurriculum(terrain, num_envs, moves, max_init_level,
                             torch.Generator().manual_seed(seed), CPU)


def tile_origins(cur: TerrainCurriculum, levels: torch.Tensor) -> torch.Tensor:
    """The tile centres of ``levels`` (one per env) in each env's type column."""
    return cur.tile_centres[levels, cur.types]


def test_the_maps_have_the_documented_grids(curriculum_map: Terrain,
                                             medium_map: Terrain) -> None:
    assert curriculum_map.tile_centres.shape == (10, 6, 3)
    assert medium_map.tile_centres.shape == (3, 6, 3)
    assert curriculum_map.tile_size == 8.0


def test_initial_levels_are_drawn_up_to_the_max_init_level_and_types_cycle(
        curriculum_map: Terrain) -> None:
    cur = build(curriculum_map, 300, max_init_level=5)
    assert cur.levels.shape == (300,) and cur.types.shape == (300,)
    # 300 draws from {0, ..., 5}: every allowed level occurs, nothing above 5
    assert set(cur.levels.tolist()) == set(range(6))
    assert cur.types.tolist() == [e % 6 for e in range(300)]
    torch.testing.assert_close(cur.origins, tile_origins(cur, cur.levels))
    assert cur.progress.tolist() == [0.0] * 300
    assert cur.commanded_distance.tolist() == [0.0] * 300
    assert cur.mean_level == pytest.approx(float(cur.levels.float().mean()))


def test_a_max_init_level_past_the_map_is_capped_at_the_top_row(curriculum_map: Terrain) -> None:
    cur = build(curriculum_map, 400, max_init_level=25)
    assert set(cur.levels.tolist()) == set(range(10))  # rows 0..9, never 10 or more
    assert set(build(curriculum_map, 50, max_init_level=0).levels.tolist()) == {0}


def test_initial_levels_follow_the_generator(curriculum_map: Terrain) -> None:
    a, b = build(curriculum_map, 64, seed=7), build(curriculum_map, 64, seed=7)
    assert torch.equal(a.levels, b.levels)
    assert not torch.equal(a.levels, build(curriculum_map, 64, seed=8).levels)


def test_a_fixed_preset_spreads_envs_over_its_tiles_and_never_moves(medium_map: Terrain) -> None:
    cur = build(medium_map, 20, moves=False)
    # level = env % rows, type = (env // rows) % cols
    assert cur.levels.tolist() == [e % 3 for e in range(20)]
    assert cur.types.tolist() == [(e // 3) % 6 for e in range(20)]
    torch.testing.assert_close(cur.origins, tile_origins(cur, cur.levels))
    levels, origins = cur.levels.clone(), cur.origins.clone()
    cur.progress[:10] = 6.0  # would be promotions
    cur.commanded_distance[10:] = 10.0  # would be demotions
    cur.update(torch.arange(20))
    assert torch.equal(cur.levels, levels)
    assert torch.equal(cur.origins, origins)


def test_curriculum_promotes_walkers_and_demotes_idlers(curriculum_map: Terrain) -> None:
    cur = build(curriculum_map, 6)
    cur.levels[:] = 3
    cur.progress[:] = torch.tensor([5.0, 0.0, 0.5, 3.0, 0.8, 0.2])
    cur.commanded_distance[:] = torch.tensor([10.0, 0.0, 10.0, 4.0, 1.0, 1.0])
    # 0: walked more than half a tile (4 m) along its commands: up
    # 1: commanded nothing, walked nothing: stays
    # 2: commanded 10 m, walked 0.5: down
    # 3: commanded 4 m, walked 3 (>= half): stays
    # 4: crashed after 1 s at 1 m/s having walked 0.8 of its 1 m: stays (a crash alone is not
    #    a demotion; legged_gym would count 20 m commanded and demote it)
    # 5: crashed after 1 s having walked 0.2 of its 1 m: down
    cur.update(torch.arange(6))
    expected = torch.tensor([4, 3, 2, 3, 3, 2])
    assert cur.levels.tolist() == expected.tolist()
    # the respawn is on the new level's tile of the env's type
    torch.testing.assert_close(cur.origins, tile_origins(cur, expected))


def test_promotion_and_demotion_thresholds_are_strict(curriculum_map: Terrain) -> None:
    cur = build(curriculum_map, 5)
    cur.levels[:] = 4
    half_tile = curriculum_map.tile_size / 2
    cur.progress[:] = torch.tensor([half_tile, half_tile + 0.01, 2.0, 1.99, 5.0])
    cur.commanded_distance[:] = torch.tensor([8.0, 8.0, 4.0, 4.0, 30.0])
    # 0: exactly half a tile is not more than half: stays (4 >= 0.5 * 8)
    # 1: just past half a tile: up
    # 2: exactly half the commanded distance is not less than half: stays
    # 3: just short of half of 4 m: down
    # 4: promoted although short of half its 30 m: a promotion wins over a demotion
    cur.update(torch.arange(5))
    assert cur.levels.tolist() == [4, 5, 4, 3, 5]


def test_levels_clamp_at_zero_and_only_the_given_envs_move(curriculum_map: Terrain) -> None:
    cur = build(curriculum_map, 4)
    cur.levels[:] = torch.tensor([0, 0, 2, 2])
    cur.progress[:] = 0.0
    cur.commanded_distance[:] = 10.0  # every env would be demoted
    origins = cur.origins.clone()
    cur.update(torch.tensor([0, 2]))
    assert cur.levels.tolist() == [0, 0, 1, 2]  # 0 stays at 0; envs 1 and 3 untouched
    torch.testing.assert_close(cur.origins[[0, 2]],
                               tile_origins(cur, torch.tensor([0, 0, 1, 2]))[[0, 2]])
    assert torch.equal(cur.origins[[1, 3]], origins[[1, 3]])


def test_passing_the_top_level_sends_to_a_random_level(curriculum_map: Terrain) -> None:
    def promote_all_from_the_top(seed: int) -> TerrainCurriculum:
        cur = build(curriculum_map, 120, seed=seed)
        cur.levels[:] = 9
        cur.progress[:] = 5.0  # > 4 m: every env passes the top level
        cur.update(torch.arange(120))
        return cur

    cur = promote_all_from_the_top(0)
    levels = cur.levels.tolist()
    assert min(levels) >= 0 and max(levels) <= 9
    assert len(set(levels)) >= 5, "120 uniform draws over 10 levels spread widely"
    torch.testing.assert_close(cur.origins, tile_origins(cur, cur.levels))
    assert torch.equal(cur.levels, promote_all_from_the_top(0).levels)  # drawn from the generator
    assert not torch.equal(cur.levels, promote_all_from_the_top(1).levels)


def test_record_walk_adds_commanded_distance_and_progress_along_the_command(
        curriculum_map: Terrain) -> None:
    cur = build(curriculum_map, 5)
    commands = torch.tensor([[1.0, 0.0, 0.3],    # +x at 1 m/s (yaw rate is not a distance)
                             [0.0, -0.5, 0.0],   # -y at 0.5 m/s
                             [0.6, 0.8, 0.0],    # oblique, 1 m/s
                             [0.0, 0.0, 0.5],    # turn on the spot: no planar command
                             [3.0, 4.0, 0.0]])   # 5 m/s along (0.6, 0.8)
    velocity = torch.tensor([[0.5, 0.2, 0.1],    # along 0.5 (vy across, vz ignored)
                             [0.3, -0.4, 0.0],   # along 0.4
                             [1.0, 1.0, 0.0],    # along 0.6 + 0.8 = 1.4
                             [2.0, 2.0, 0.0],    # no command: no progress
                             [1.0, 0.0, 0.0]])   # along 0.6
    dt = 0.02
    cur.record_walk(commands, velocity, dt)
    torch.testing.assert_close(cur.commanded_distance,
                               torch.tensor([1.0, 0.5, 1.0, 0.0, 5.0]) * dt)
    torch.testing.assert_close(cur.progress, torch.tensor([0.5, 0.4, 1.4, 0.0, 0.6]) * dt)
    cur.record_walk(commands, -velocity, dt)  # walking back undoes the progress
    torch.testing.assert_close(cur.commanded_distance,
                               torch.tensor([1.0, 0.5, 1.0, 0.0, 5.0]) * 2 * dt)
    torch.testing.assert_close(cur.progress, torch.zeros(5))


def test_reset_walk_zeroes_only_the_given_envs(curriculum_map: Terrain) -> None:
    cur = build(curriculum_map, 4)
    cur.progress[:] = torch.tensor([1.0, 2.0, 3.0, 4.0])
    cur.commanded_distance[:] = torch.tensor([5.0, 6.0, 7.0, 8.0])
    cur.reset_walk(torch.tensor([1, 3]))
    assert cur.progress.tolist() == [1.0, 0.0, 3.0, 0.0]
    assert cur.commanded_distance.tolist() == [5.0, 0.0, 7.0, 0.0]


def test_mean_level_is_the_mean_over_envs(curriculum_map: Terrain) -> None:
    cur = build(curriculum_map, 4)
    cur.levels[:] = torch.tensor([0, 1, 4, 9])
    assert cur.mean_level == pytest.approx(3.5)


def test_state_dict_round_trip_restores_levels_and_origins(curriculum_map: Terrain) -> None:
    source = build(curriculum_map, 8, seed=0)
    source.levels[:] = torch.tensor([9, 0, 3, 3, 7, 1, 2, 8])
    state = source.state_dict()
    assert set(state) == {"terrain_levels"}
    source.levels[:] = 0  # the state is a copy, not a view
    assert state["terrain_levels"].tolist() == [9, 0, 3, 3, 7, 1, 2, 8]

    target = build(curriculum_map, 8, seed=3)
    target.load_state_dict(state)
    assert target.levels.tolist() == [9, 0, 3, 3, 7, 1, 2, 8]
    torch.testing.assert_close(target.origins, tile_origins(target, state["terrain_levels"]))


def test_loading_levels_of_another_env_count_names_both_shapes(curriculum_map: Terrain) -> None:
    cur = build(curriculum_map, 5)
    levels = cur.levels.clone()
    with pytest.raises(ValueError, match=r"shape \(3,\).*\(5,\)"):
        cur.load_state_dict({"terrain_levels": torch.zeros(3, dtype=torch.long)})
    assert torch.equal(cur.levels, levels)  # nothing was overwritten


def test_loading_levels_outside_the_terrain_is_refused_before_anything_changes() -> None:
    medium = make_terrain("medium", seed=0)  # 3 rows of levels
    cur = TerrainCurriculum(medium, 4, False, 5, torch.Generator().manual_seed(0),
                            torch.device("cpu"))
    levels, origins = cur.levels.clone(), cur.origins.clone()
    for bad, what in (([0, 1, 7, 2], r"\[0, 2\].*\[0, 7\]"), ([0.0, 1.0, 2.0, 0.5], "float")):
        with pytest.raises(ValueError, match=what):
            cur.load_state_dict({"terrain_levels": torch.tensor(bad)})
        assert torch.equal(cur.levels, levels) and torch.equal(cur.origins, origins)
