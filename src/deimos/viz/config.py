"""What ``deimos play`` renders and ``deimos fear-map`` draws: their command lines.

Kept apart from :mod:`deimos.viz.play` and :mod:`deimos.viz.fearmap` so that the CLI can read
them without importing MuJoCo (``deimos.viz.play`` sets ``MUJOCO_GL`` before MuJoCo loads).
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["FearMapArgs", "PlayConfig"]


@dataclass(frozen=True)
class PlayConfig:
    """Render a checkpoint's deterministic policy headless to an MP4 (needs the video extra)."""

    checkpoint: str
    """A model_<it>.pt inside a run's checkpoints/ folder."""
    out: str = "video.mp4"
    terrain: str = "medium"
    """flat, easy, medium, hard or curriculum."""
    goal_period: float = 2.0
    """Seconds between goal changes."""
    sampler: str = "uniform"
    """Who picks the goals; the checkpoint's own sampler is loaded with its trained state."""
    seconds: float = 20.0
    num_envs: int = 4
    follow: int = 0
    """The env the camera follows."""
    width: int = 640
    height: int = 480
    fps: int = 25
    """Frames per second; the control rate (50 Hz) must be a whole multiple of it."""
    seed: int = 0
    png: str | None = None
    """Also write one frame as a PNG here (the frame at ``png_at`` seconds)."""
    png_at: float | None = None
    """Seconds into the video of the PNG frame; default the middle."""


@dataclass(frozen=True)
class FearMapArgs:
    """Draw a DEIMOS fear network over a 2-D slice of next goals, at states from real rollouts."""

    checkpoint: str
    """A model_<it>.pt, or a run directory (one row per checkpoint, evenly spread)."""
    out: str = "fear_map.png"
    dims: str = "vx,vy"
    """The two goal dims of the slice; the others stay at the centre of the goal space."""
    resolution: int = 41
    """Grid points per axis."""
    max_checkpoints: int = 4
    """With a run directory: at most this many checkpoints, evenly spread."""
    terrain: str = "medium"
    """Terrain of the rollouts that provide the states."""
    rollout_seconds: float = 4.0
    seed: int = 0
