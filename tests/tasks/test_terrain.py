import numpy as np
import pytest

from deimos.tasks.terrain import (
    LEGGED_GYM_HEIGHTS,
    PRESETS,
    TERRAIN_TYPES,
    TerrainConfig,
    make_terrain,
    tile_heights,
)

CFG = TerrainConfig(**LEGGED_GYM_HEIGHTS)
"""legged_gym's heights (task v1's): the formulas below are hand-computed against them."""


def tile(kind: str, level: int, seed: int = 0, cfg: TerrainConfig = CFG) -> np.ndarray:
    return tile_heights(kind, level, cfg, np.random.default_rng(seed))


def test_task_v2_heights_follow_isaac_labs_go1_rough_terrain() -> None:
    # Isaac Lab's Go1 rough task: random rough 0.01-0.06 m, boxes 0.025-0.1 m over its range;
    # here over d = level / 10, at medium (levels 4-6): rough 0.03-0.04, boxes 0.055-0.07.
    v2 = TerrainConfig()
    for level in (0, 4, 6, 9):
        d = level / 10
        rough = np.abs(tile("random_rough", level, cfg=v2)).max()
        assert rough <= 0.01 + 0.05 * d + 1e-9
        boxes = np.unique(np.abs(tile("discrete", level, seed=1, cfg=v2)))
        top = np.round((0.025 + 0.075 * d) / 0.005) * 0.005
        assert boxes.max() == pytest.approx(top)
    noise = tile("rough_slope", 4, cfg=v2) + tile("smooth_slope", 4, cfg=v2)
    assert np.abs(noise).max() <= 0.03 + 1e-9
    # Stairs and slopes are kept: the same tiles as legged_gym's.
    for kind in ("stairs_up", "stairs_down", "smooth_slope"):
        np.testing.assert_array_equal(tile(kind, 5, cfg=v2), tile(kind, 5))


def test_smooth_slope_platform_height_is_hand_computed() -> None:
    # level 4: slope 0.16; peak 0.16 * 0.1 * 80 / 2 = 0.64 m; the 3 m platform edge sits at
    # ramp (40 - 15) / 40 = 0.625 in x and y: 0.64 * 0.625^2 = 0.25 m, and clips the pyramid.
    h = tile("smooth_slope", 4)
    assert h.shape == (80, 80)
    assert h[40, 40] == pytest.approx(0.25)
    assert h.max() == pytest.approx(0.25)
    assert h.min() == pytest.approx(0.0)


def test_rough_slope_goes_down_and_is_noised() -> None:
    h = tile("rough_slope", 4)
    base = -tile("smooth_slope", 4)
    noise = h - base
    assert np.abs(noise).max() <= 0.05 + 1e-9
    assert noise.std() > 0.01


@pytest.mark.parametrize(("kind", "sign"), [("stairs_up", 1.0), ("stairs_down", -1.0)])
def test_stairs_rise_by_legged_gym_risers(kind: str, sign: float) -> None:
    # level 5: riser 0.05 + 0.18 * 0.5 = 0.14 m; 0.31 m treads (3 samples) shrink the 80-sample
    # square by 6 per step until it is at most 30 wide: 9 steps, centre at 9 * 0.14 = 1.26 m.
    h = tile(kind, 5)
    assert h[40, 40] == pytest.approx(sign * 1.26)
    steps = np.unique(np.round(h[:, 40] / 0.14, 6))
    np.testing.assert_allclose(np.sort(np.abs(steps)), np.arange(10))


def test_discrete_obstacles_take_four_heights_and_keep_the_platform_flat() -> None:
    h = tile("discrete", 5, seed=1)
    height = 0.05 + 0.2 * 0.5
    allowed = np.round(np.array([0.0, height, -height, height / 2, -height / 2]) / 0.005) * 0.005
    assert set(np.unique(h)).issubset(set(allowed))
    assert np.all(h[25:55, 25:55] == 0.0)


def test_random_rough_amplitude_grows_with_level() -> None:
    amps = [np.abs(tile("random_rough", level)).max() for level in (0, 9)]
    assert amps[0] <= 0.02 + 1e-9 < amps[1] <= 0.02 + 0.08 * 0.9 + 1e-9


def test_heights_are_quantised_to_the_vertical_scale() -> None:
    for kind in TERRAIN_TYPES:
        h = tile(kind, 7)
        np.testing.assert_allclose(h / 0.005, np.round(h / 0.005), atol=1e-6)


def test_presets_contain_the_documented_levels() -> None:
    assert PRESETS == {"flat": (), "easy": (1, 2, 3), "medium": (4, 5, 6), "hard": (7, 8, 9)}
    flat = make_terrain("flat")
    assert np.all(flat.heights == 0.0) and flat.types == ("flat",)
    for name, levels in PRESETS.items():
        if not levels:
            continue
        terrain = make_terrain(name)
        assert terrain.levels == levels and terrain.types == TERRAIN_TYPES
        assert terrain.tile_centres.shape == (len(levels), len(TERRAIN_TYPES), 3)
    spread = [np.ptp(make_terrain(n).heights) for n in ("easy", "medium", "hard")]
    assert spread[0] < spread[1] < spread[2]


def test_curriculum_map_layout_and_spawn_heights() -> None:
    terrain = make_terrain("curriculum", seed=0)
    assert terrain.levels == tuple(range(10))
    # 10 levels x 6 types of 80 samples, a 100-sample border on each side, one closing sample.
    assert terrain.heights.shape == (2 * 100 + 10 * 80 + 1, 2 * 100 + 6 * 80 + 1)
    stairs = TERRAIN_TYPES.index("stairs_up")
    for level in range(10):
        centre = terrain.tile_centres[level, stairs]
        assert centre[2] == pytest.approx(float(terrain.height_at(centre[0], centre[1])))
    # Stairs of level 9 rise 0.05 + 0.162 = 0.212 per step, 9 steps: 1.908, quantised to 1.91.
    assert terrain.tile_centres[9, stairs, 2] == pytest.approx(1.91)


def test_same_seed_same_map_and_bad_names() -> None:
    a, b = make_terrain("hard", seed=4), make_terrain("hard", seed=4)
    assert np.array_equal(a.heights, b.heights)
    assert not np.array_equal(a.heights, make_terrain("hard", seed=5).heights)
    with pytest.raises(ValueError, match="unknown terrain 'steep'"):
        make_terrain("steep")
    with pytest.raises(ValueError, match="unknown terrain type"):
        tile("lava", 1)
    with pytest.raises(ValueError, match="level=10"):
        tile("stairs_up", 10)
