"""legged_gym-style terrain: a grid of tiles of six types at ten difficulty levels, as heights.

Vocabulary and formulas follow legged_gym (``terrain.py`` / isaacgym ``terrain_utils``), with
difficulty ``d = level / num_levels`` for ``level = 0 .. num_levels - 1``:

=================  ==========================================================================
type               heights
=================  ==========================================================================
``smooth_slope``   pyramid of slope ``0.4 d`` (rising towards a 3 m flat centre platform)
``rough_slope``    the same pyramid, sloping *down*, plus uniform noise ±``n`` on a 0.2 m grid
``stairs_up``      pyramid stairs, 0.31 m treads, riser ``0.05 + 0.18 d``
``stairs_down``    the same with negative risers
``random_rough``   uniform noise ±``(a₀ + a₁ d)`` m on a 0.2 m grid
``discrete``       20 random 1-2 m rectangles of height ±``(b₀ + b₁ d)`` (or half of it)
=================  ==========================================================================

legged_gym's amplitudes (``n`` = 0.05, ``a`` = 0.02 + 0.08 d, ``b`` = 0.05 + 0.2 d) are sized for
an A1/ANYmal; the defaults (``n`` = 0.03, ``a`` = 0.01 + 0.05 d, ``b`` = 0.025 + 0.075 d) follow
Isaac Lab's Go1 rough task, which shrinks the noise and the boxes for the small robot (random
rough 0.01-0.06 m, boxes 0.025-0.1 m) and keeps the stairs and slopes.
:data:`LEGGED_GYM_HEIGHTS` holds legged_gym's.

Rows of the grid are levels (x), columns are types (y); each tile is ``tile_size`` metres
square with its platform at the centre, where robots spawn. A flat border surrounds the grid.

Evaluation presets (the paper's "easy", "medium", "hard" in order of increasing steepness and
amplitude on noised surfaces, plus ``flat``): every type, at levels

- ``flat``: a plane;
- ``easy``: levels 1, 2, 3 (d = 0.1-0.3);
- ``medium``: levels 4, 5, 6 (d = 0.4-0.6);
- ``hard``: levels 7, 8, 9 (d = 0.7-0.9).

Heights are metres; the map is quantised to ``vertical_scale`` (5 mm) as in legged_gym.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from deimos.tasks.terrain_presets import PRESETS

__all__ = ["LEGGED_GYM_HEIGHTS", "PRESETS", "TERRAIN_TYPES", "Terrain", "TerrainConfig",
           "make_terrain", "tile_heights"]

TERRAIN_TYPES = ("smooth_slope", "rough_slope", "stairs_up", "stairs_down", "random_rough",
                 "discrete")


@dataclass(frozen=True)
class TerrainConfig:
    """Geometry of the terrain map."""

    tile_size: float = 8.0
    """Side of one square tile (m); legged_gym uses 8 m."""
    horizontal_scale: float = 0.1
    """Metres between height samples."""
    vertical_scale: float = 0.005
    """Height quantum (m)."""
    border: float = 10.0
    """Flat border around the grid (m)."""
    num_levels: int = 10
    """Difficulty levels of the training curriculum."""
    platform_size: float = 3.0
    """Flat spawn platform at each tile centre (m)."""
    rough_slope_noise: float = 0.03
    """Noise amplitude (m) on ``rough_slope`` tiles."""
    random_rough: tuple[float, float] = (0.01, 0.05)
    """``random_rough`` amplitude ``a₀ + a₁ d`` (m)."""
    discrete_height: tuple[float, float] = (0.025, 0.075)
    """``discrete`` obstacle height ``b₀ + b₁ d`` (m)."""


LEGGED_GYM_HEIGHTS = {"rough_slope_noise": 0.05, "random_rough": (0.02, 0.08),
                      "discrete_height": (0.05, 0.2)}
"""legged_gym's noise and obstacle heights (task v1's), as :class:`TerrainConfig` fields."""


@dataclass(frozen=True)
class Terrain:
    """A height map with its tiles.

    Attributes:
        heights: ``(nx, ny)`` metres; sample ``(i, j)`` sits at ``origin + (i, j) * hs``.
        origin: World ``(x, y)`` of sample ``(0, 0)``.
        horizontal_scale: Metres between samples.
        levels: The level of each grid row, ``(rows,)``.
        types: The type name of each grid column.
        tile_centres: ``(rows, cols, 3)`` world position of each tile's centre (spawn point),
            with the ground height there.
        tile_size: Tile side (m).

    """

    heights: np.ndarray
    origin: tuple[float, float]
    horizontal_scale: float
    levels: tuple[int, ...]
    types: tuple[str, ...]
    tile_centres: np.ndarray
    tile_size: float

    def height_at(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Ground height at world points (nearest sample; outside the map: the edge value).

        Vectorised with flat indexing into the float32 map (the 17 x 11 height scan of 1024
        envs is one call); indices are computed in place, in as few passes as possible.
        """
        inv = 1.0 / self.horizontal_scale
        nx, ny = self.heights.shape
        shape = np.shape(x)
        x, y = np.asarray(x).reshape(-1), np.asarray(y).reshape(-1)
        dtype = x.dtype if x.dtype == np.float32 else np.dtype(np.float64)
        i = (x * dtype.type(inv) + dtype.type(0.5 - self.origin[0] * inv)).astype(np.intp)
        j = (y * dtype.type(inv) + dtype.type(0.5 - self.origin[1] * inv)).astype(np.intp)
        np.clip(i, 0, nx - 1, out=i)
        np.clip(j, 0, ny - 1, out=j)
        i *= ny
        i += j
        return self._flat[i].reshape(shape)

    @property
    def _flat(self) -> np.ndarray:
        return self.heights.reshape(-1)

    @property
    def centre(self) -> tuple[float, float]:
        """World (x, y) of the map's centre (the heightfield geom's position)."""
        nx, ny = self.heights.shape
        hs = self.horizontal_scale
        return (self.origin[0] + (nx - 1) * hs / 2, self.origin[1] + (ny - 1) * hs / 2)


# ---------------------------------------------------------------------- tile generators
def _pixels(metres: float, hs: float) -> int:
    return int(metres / hs)


def _pyramid_slope(n: int, slope: float, hs: float, platform: float) -> np.ndarray:
    centre = n // 2
    ramp = (centre - np.abs(centre - np.arange(n))) / centre
    max_height = slope * hs * n / 2  # slope x half the tile width, in metres
    h = max_height * ramp[:, None] * ramp[None, :]
    p = _pixels(platform, hs) // 2
    edge = h[centre - p, centre - p]
    return np.clip(h, min(edge, 0.0), max(edge, 0.0))


def _random_uniform(n: int, amplitude: float, hs: float, rng: np.random.Generator,
                    step: float = 0.005, grid: float = 0.2) -> np.ndarray:
    top = np.floor(amplitude / step + 1e-9) * step  # the largest multiple of step <= amplitude
    levels = np.arange(-top, top + step / 2, step)
    m = max(2, int(n * hs / grid))
    coarse = rng.choice(levels, size=(m, m))
    # Bilinear upsampling of the coarse grid to n x n samples (legged_gym: linear spline).
    src = np.linspace(0.0, 1.0, m)
    dst = np.linspace(0.0, 1.0, n)
    rows = np.stack([np.interp(dst, src, coarse[:, k]) for k in range(m)], axis=1)
    return np.stack([np.interp(dst, src, rows[k]) for k in range(n)], axis=0)


def _pyramid_stairs(n: int, riser: float, hs: float, platform: float,
                    tread: float = 0.31) -> np.ndarray:
    h = np.zeros((n, n))
    w = _pixels(tread, hs)
    p = _pixels(platform, hs)
    start, stop, height = 0, n, 0.0
    while stop - start > p:
        start += w
        stop -= w
        height += riser
        h[start:stop, start:stop] = height
    return h


def _discrete(n: int, height: float, hs: float, platform: float,
              rng: np.random.Generator, count: int = 20) -> np.ndarray:
    h = np.zeros((n, n))
    sizes = range(_pixels(1.0, hs), _pixels(2.0, hs), 4)
    heights = (-height, -height / 2, height / 2, height)
    for _ in range(count):
        a, b = rng.choice(sizes), rng.choice(sizes)
        i, j = rng.choice(range(0, n - a, 4)), rng.choice(range(0, n - b, 4))
        h[i:i + a, j:j + b] = rng.choice(heights)
    p = _pixels(platform, hs)
    lo, hi = (n - p) // 2, (n + p) // 2
    h[lo:hi, lo:hi] = 0.0
    return h


def tile_heights(kind: str, level: int, cfg: TerrainConfig,
                 rng: np.random.Generator) -> np.ndarray:
    """Heights ``(n, n)`` in metres of one tile of type ``kind`` at ``level``."""
    if kind not in TERRAIN_TYPES:
        raise ValueError(f"unknown terrain type {kind!r}; known: {', '.join(TERRAIN_TYPES)}")
    if not 0 <= level < cfg.num_levels:
        raise ValueError(f"level={level} outside [0, {cfg.num_levels - 1}]")
    d = level / cfg.num_levels
    hs, plat = cfg.horizontal_scale, cfg.platform_size
    n = _pixels(cfg.tile_size, hs)
    if kind == "smooth_slope":
        h = _pyramid_slope(n, 0.4 * d, hs, plat)
    elif kind == "rough_slope":
        h = _pyramid_slope(n, -0.4 * d, hs, plat) + _random_uniform(n, cfg.rough_slope_noise,
                                                                hs, rng)
    elif kind == "stairs_up":
        h = _pyramid_stairs(n, 0.05 + 0.18 * d, hs, plat)
    elif kind == "stairs_down":
        h = _pyramid_stairs(n, -(0.05 + 0.18 * d), hs, plat)
    elif kind == "random_rough":
        h = _random_uniform(n, cfg.random_rough[0] + cfg.random_rough[1] * d, hs, rng)
    else:
        h = _discrete(n, cfg.discrete_height[0] + cfg.discrete_height[1] * d, hs, plat, rng)
    return np.round(h / cfg.vertical_scale) * cfg.vertical_scale


def make_terrain(kind: str = "curriculum", cfg: TerrainConfig | None = None,
                 seed: int = 0) -> Terrain:
    """Build the training curriculum map or an evaluation preset.

    Args:
        kind: ``"curriculum"`` (all ``num_levels`` levels x six types) or a key of
            :data:`PRESETS` (``flat``, ``easy``, ``medium``, ``hard``).
        cfg: Terrain geometry.
        seed: Seed of the random tiles (rough noise, obstacles).

    """
    cfg = cfg or TerrainConfig()
    if kind == "curriculum":
        levels: tuple[int, ...] = tuple(range(cfg.num_levels))
    elif kind in PRESETS:
        levels = PRESETS[kind]
    else:
        raise ValueError(f"unknown terrain {kind!r}; known: 'curriculum', "
                         f"{', '.join(repr(k) for k in PRESETS)}")
    rng = np.random.default_rng(seed)
    hs = cfg.horizontal_scale
    n = _pixels(cfg.tile_size, hs)
    b = _pixels(cfg.border, hs)
    rows = max(1, len(levels))
    cols = len(TERRAIN_TYPES) if levels else 1
    heights = np.zeros((2 * b + rows * n + 1, 2 * b + cols * n + 1), dtype=np.float32)
    centres = np.zeros((rows, cols, 3))
    for r, level in enumerate(levels):
        for c, kind_name in enumerate(TERRAIN_TYPES):
            tile = tile_heights(kind_name, level, cfg, rng)
            heights[b + r * n:b + (r + 1) * n, b + c * n:b + (c + 1) * n] = tile
    origin = (-(heights.shape[0] - 1) * hs / 2, -(heights.shape[1] - 1) * hs / 2)
    terrain = Terrain(heights=heights, origin=origin, horizontal_scale=hs,
                      levels=levels if levels else (0,),
                      types=TERRAIN_TYPES if levels else ("flat",), tile_centres=centres,
                      tile_size=cfg.tile_size)
    for r in range(rows):
        for c in range(cols):
            x = origin[0] + (b + (r + 0.5) * n) * hs
            y = origin[1] + (b + (c + 0.5) * n) * hs
            centres[r, c] = (x, y, float(terrain.height_at(np.array(x), np.array(y))))
    return terrain
