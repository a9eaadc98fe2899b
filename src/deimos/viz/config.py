"""What ``deimos play`` renders: its configuration, which is also its command line.

Kept apart from :mod:`deimos.viz.play` so that the CLI can read it without importing MuJoCo
(``deimos.viz.play`` sets ``MUJOCO_GL`` before MuJoCo loads).
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["PlayConfig"]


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
