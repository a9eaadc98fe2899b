"""``deimos play``: a checkpoint's deterministic policy rendered headless to an MP4.

The robots step as one ``mujoco.batch.Batch`` in a :class:`~deimos.tasks.env.GoalTrackingEnv`
with the evaluation protocol's settings (no noise, pushes or randomisation). Before every frame
the followed env's ``qpos`` / ``qvel`` are copied out of the batch into one ``MjData`` that
``mujoco.Renderer`` draws, so the video shows exactly the states that were simulated, never a
re-simulation.

Drawn into MuJoCo's scene (world-space markers): the commanded base velocity (green arrow) and
the actual one (blue arrow) above the trunk, the arm's target (magenta ball, quad-arm), a red
ball where each crash happened and a yellow post where each goal change happened. Drawn onto
the image with Pillow: a caption (time, crashes, goal changes, the command in physical units)
and a red (crash) or yellow (goal change) frame border for a moment after the event.

``MUJOCO_GL`` defaults to ``egl`` (set when this module is imported, before MuJoCo: MuJoCo reads
it once, at its own import); without a GPU, EGL runs on Mesa's llvmpipe. Encoding uses
imageio-ffmpeg (the ``video`` extra), whose wheel ships an ffmpeg binary.
"""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")  # before MuJoCo is imported: it reads it once

import copy
import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
import torch

from deimos.tasks.quaternion import quat_yaw
from deimos.train.checkpoints import checkpoint_config
from deimos.viz.checkpoints import load_sampler_state
from deimos.viz.config import PlayConfig

__all__ = ["PlayConfig", "PlayResult", "render_video", "require_video"]

_GREEN, _BLUE = (0.1, 0.85, 0.2, 1.0), (0.2, 0.45, 1.0, 1.0)
_MAGENTA, _RED, _YELLOW = (0.95, 0.1, 0.9, 0.9), (0.95, 0.1, 0.1, 0.8), (1.0, 0.85, 0.1, 0.9)
_FLASH_S = {"crash": 0.8, "goal": 0.3}
"""How long the frame border shows an event (s)."""
_MAX_MARKS = 40
"""World markers kept (the oldest go first)."""


@dataclass
class PlayResult:
    """What was rendered."""

    path: Path
    frames: int
    crashes: int
    """Crashes of the followed robot."""
    crashes_all: int
    """Crashes of all envs."""
    goal_changes: int
    render_seconds: float
    """Wall time spent making frames (scene, render, caption), not simulating or encoding."""
    notes: list[str] = field(default_factory=list)

    @property
    def render_fps(self) -> float:
        """Frames made per second of rendering."""
        return self.frames / max(self.render_seconds, 1e-9)


def require_video() -> Any:
    """The ``imageio_ffmpeg`` module, or a one-line error naming the ``video`` extra."""
    try:
        import imageio_ffmpeg
    except ImportError:
        raise ModuleNotFoundError(
            "`deimos play` encodes MP4 with imageio-ffmpeg, which is not installed: "
            "pip install 'deimos-rl[video]'") from None
    return imageio_ffmpeg


def _check(cfg: PlayConfig, control_dt: float) -> int:
    """Validate the numbers of ``cfg``; return control steps per frame."""
    problems = []
    if not (cfg.seconds > 0 and math.isfinite(cfg.seconds)):
        problems.append(f"--seconds {cfg.seconds} (> 0)")
    if cfg.width < 16 or cfg.height < 16 or cfg.width % 2 or cfg.height % 2:
        problems.append(f"--width {cfg.width} --height {cfg.height} (even, >= 16: H.264 needs "
                        "even sizes)")
    if cfg.png_at is not None and not 0 <= cfg.png_at < cfg.seconds:
        problems.append(f"--png-at {cfg.png_at} (inside the video: 0 to --seconds "
                        f"{cfg.seconds})")
    if not 0 <= cfg.follow < cfg.num_envs:
        problems.append(f"--follow {cfg.follow} (an env id below --num-envs {cfg.num_envs})")
    every = 1.0 / (cfg.fps * control_dt) if cfg.fps > 0 else 0.0
    if cfg.fps <= 0 or abs(every - round(every)) > 1e-6:
        rate = round(1 / control_dt)
        fine = [str(rate // k) for k in range(1, rate + 1) if rate % k == 0][:6]
        problems.append(f"--fps {cfg.fps} (must divide the {rate} Hz control rate: "
                        f"{', '.join(fine)}, ...)")
    if problems:
        raise ValueError("bad play settings: " + "; ".join(problems))
    return round(every)


def render_video(cfg: PlayConfig) -> PlayResult:
    """Simulate ``cfg.seconds`` of the checkpoint's mean action and write the MP4.

    Raises:
        ModuleNotFoundError: Without imageio-ffmpeg (naming the ``video`` extra).
        ValueError: For a missing checkpoint or config.json, an unknown sampler or terrain, or
            bad sizes; the message names it.

    """
    ffmpeg = require_video()
    from deimos.tasks import EnvConfig, evaluation_overrides, make_env, run_settings
    from deimos.train.checkpoints import load_policy

    ckpt = Path(cfg.checkpoint)
    config = checkpoint_config(ckpt)
    every = _check(cfg, EnvConfig().control_dt)
    notes: list[str] = []
    own = cfg.sampler == config["sampler"]
    env = make_env(config["task"], cfg.num_envs, sampler=cfg.sampler,
                   sampler_kwargs=config.get("sampler_kwargs", {}) if own else None,
                   terrain=cfg.terrain, goal_period=cfg.goal_period, seed=cfg.seed,
                   **{**run_settings(config), **evaluation_overrides()})
    sampler = env.director.sampler
    if own:
        _, state = load_sampler_state(ckpt)
        if state is not None:
            sampler.load_state_dict(state)
    if sampler.learned and not getattr(sampler, "choosing", False):
        notes.append(f"sampler {cfg.sampler!r} has no trained state here (it is not the run's "
                     f"{config['sampler']!r}, or not warm or still in its warm-up): it picks "
                     "goals uniformly")
    policy = load_policy(ckpt)
    scene = _Scene(env, cfg)
    steps = round(cfg.seconds / env.cfg.control_dt)
    png_step = round((cfg.png_at if cfg.png_at is not None else cfg.seconds / 2)
                     / env.cfg.control_dt) // every * every
    out = Path(cfg.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(out.stem + ".tmp" + out.suffix)  # ffmpeg picks the format by suffix
    writer = ffmpeg.write_frames(str(tmp), (cfg.width, cfg.height), fps=cfg.fps,
                                 codec="libx264", macro_block_size=2, ffmpeg_log_level="error")
    writer.send(None)
    frames, render_s, crashes_all = 0, 0.0, 0
    obs = env.get_observations()["policy"]
    try:
        with torch.inference_mode():
            for step in range(steps):
                if step % every == 0:
                    t0 = time.perf_counter()
                    image = scene.frame(step * env.cfg.control_dt)
                    render_s += time.perf_counter() - t0
                    writer.send(image.tobytes())
                    frames += 1
                    if cfg.png is not None and step == png_step:
                        _save_png(image, Path(cfg.png))
                before = scene.base_position()
                goal = env.director.goals[cfg.follow].clone()
                td, _, done, extras = env.step(policy(obs))
                obs = td["policy"]
                crashed = done & ~extras["time_outs"]
                crashes_all += int(crashed.sum())
                t = (step + 1) * env.cfg.control_dt
                if bool(crashed[cfg.follow]):
                    scene.mark("crash", t, before)
                elif not bool(done[cfg.follow]) and not torch.equal(
                        goal, env.director.goals[cfg.follow]):
                    scene.mark("goal", t, scene.ground_below())
        writer.close()
        os.replace(tmp, out)
    finally:
        writer.close()
        tmp.unlink(missing_ok=True)
        scene.close()
    return PlayResult(out, frames, scene.counts["crash"], crashes_all, scene.counts["goal"],
                      render_s, notes)


def _save_png(image: np.ndarray, path: Path) -> None:
    from PIL import Image

    path.parent.mkdir(parents=True, exist_ok=True)
    Image.fromarray(image).save(path)


class _Scene:
    """One renderer following one env of the batch, with markers and a caption."""

    def __init__(self, env: Any, cfg: PlayConfig) -> None:
        self.env, self.cfg, self.i = env, cfg, cfg.follow
        model = copy.deepcopy(env.mj_model)  # visual settings only; the batch keeps its own
        model.vis.global_.offwidth = max(model.vis.global_.offwidth, cfg.width)
        model.vis.global_.offheight = max(model.vis.global_.offheight, cfg.height)
        model.vis.headlight.ambient[:] = 0.35
        model.vis.headlight.diffuse[:] = 0.65
        self.model, self.data = model, mujoco.MjData(model)
        try:
            self.renderer = mujoco.Renderer(model, cfg.height, cfg.width)
        except Exception as exc:  # the GL backend's own errors (EGL, GLFW) differ in type
            raise ValueError(f"cannot open an offscreen renderer with MUJOCO_GL="
                             f"{os.environ.get('MUJOCO_GL')!r} ({type(exc).__name__}: {exc}); "
                             "headless rendering needs EGL (libegl1, libgbm1)") from None
        self.camera = mujoco.MjvCamera()
        self.camera.distance, self.camera.elevation, self.camera.azimuth = 2.4, -22.0, 135.0
        self.qpos, self.qvel = env.sim.qpos, env.sim.qvel
        self.marks: list[tuple[str, float, np.ndarray]] = []
        self.counts = {"crash": 0, "goal": 0}
        self.font = _font(max(10, cfg.height // 32))

    def close(self) -> None:
        self.renderer.close()

    def base_position(self) -> np.ndarray:
        """World position of the followed robot's trunk now."""
        return np.array(self.qpos[self.i, :3], dtype=np.float64)

    def ground_below(self) -> np.ndarray:
        """The terrain point under the followed robot's trunk."""
        x, y = (float(v) for v in self.qpos[self.i, :2])
        return np.array([x, y, float(self.env.terrain.height_at(np.array(x), np.array(y)))])

    def mark(self, kind: str, t: float, where: np.ndarray) -> None:
        """Remember an event (``crash`` or ``goal``) at ``where``, shown from then on."""
        self.counts[kind] += 1
        self.marks = [*self.marks, (kind, t, where.copy())][-_MAX_MARKS:]

    def frame(self, t: float) -> np.ndarray:
        """The image ``(H, W, 3)`` of the followed env's current state at video time ``t``."""
        d, i = self.data, self.i
        d.qpos[:] = self.qpos[i]
        d.qvel[:] = self.qvel[i]
        mujoco.mj_forward(self.model, d)
        self.camera.lookat[:] = d.qpos[:3]
        self.renderer.update_scene(d, self.camera)
        self._draw_markers(self.renderer.scene)
        return self._caption(self.renderer.render(), t)

    def _draw_markers(self, scene: Any) -> None:
        d, env = self.data, self.env
        pos, yaw = d.qpos[:3].copy(), quat_yaw(d.qpos[3:7])
        command = env.commands[self.i].cpu().numpy().astype(np.float64)
        top = pos + np.array([0.0, 0.0, 0.25])
        c, s = math.cos(yaw), math.sin(yaw)
        wanted = np.array([c * command[0] - s * command[1], s * command[0] + c * command[1], 0])
        actual = np.array([d.qvel[0], d.qvel[1], 0.0])
        _arrow(scene, top, top + 0.6 * wanted, 0.025, _GREEN)
        higher = top + np.array([0.0, 0.0, 0.06])
        _arrow(scene, higher, higher + 0.6 * actual, 0.02, _BLUE)
        if command.size == 6:  # quad-arm: the end-effector target, given in the trunk frame
            rot = np.zeros(9)
            mujoco.mju_quat2Mat(rot, d.qpos[3:7])
            _ball(scene, pos + rot.reshape(3, 3) @ command[3:6], 0.035, _MAGENTA)
        for kind, _, where in self.marks:
            if kind == "crash":
                _ball(scene, where, 0.14, _RED)
            else:
                _disc(scene, where, _YELLOW)

    def _caption(self, image: np.ndarray, t: float) -> np.ndarray:
        from PIL import Image, ImageDraw

        cmd = self.env.commands[self.i].tolist()
        text = f"goal vx {cmd[0]:+.2f} vy {cmd[1]:+.2f} m/s  yaw {cmd[2]:+.2f} rad/s"
        if len(cmd) == 6:
            text += f"  arm ({cmd[3]:.2f}, {cmd[4]:+.2f}, {cmd[5]:.2f}) m"
        lines = [f"t {t:5.2f} s   crashes {self.counts['crash']}   goal changes "
                 f"{self.counts['goal']}", text,
                 "green: commanded velocity  blue: actual"
                 + ("  magenta: arm target" if len(cmd) == 6 else "")]
        img = Image.fromarray(image)
        draw = ImageDraw.Draw(img, "RGBA")
        size = getattr(self.font, "size", 11)
        draw.rectangle((0, 0, img.width, int(size * 1.25 * len(lines)) + 6), fill=(0, 0, 0, 150))
        for k, line in enumerate(lines):
            draw.text((6, 3 + int(k * size * 1.25)), line, fill=(255, 255, 255), font=self.font)
        recent = [kind for kind, when, _ in self.marks if 0 <= t - when <= _FLASH_S[kind]]
        if recent:
            colour = (230, 30, 30) if "crash" in recent else (255, 215, 30)
            width = max(3, img.height // 60)
            draw.rectangle((0, 0, img.width - 1, img.height - 1), outline=colour, width=width)
            label = "CRASH" if "crash" in recent else "GOAL CHANGE"
            draw.text((6, img.height - size - 8), label, fill=colour, font=self.font)
        return np.asarray(img)


def _font(size: int) -> Any:
    from PIL import ImageFont

    try:
        return ImageFont.load_default(size=size)
    except (TypeError, OSError):  # Pillow without FreeType: its fixed bitmap font
        return ImageFont.load_default()


def _new_geom(scene: Any) -> Any | None:
    if scene.ngeom >= scene.maxgeom:
        return None
    scene.ngeom += 1
    return scene.geoms[scene.ngeom - 1]


def _arrow(scene: Any, start: np.ndarray, end: np.ndarray, width: float,
           rgba: tuple[float, ...]) -> None:
    if np.linalg.norm(end - start) < 1e-3 or (g := _new_geom(scene)) is None:
        return
    mujoco.mjv_initGeom(g, mujoco.mjtGeom.mjGEOM_ARROW, np.zeros(3), np.zeros(3), np.zeros(9),
                        np.array(rgba, dtype=np.float32))
    mujoco.mjv_connector(g, mujoco.mjtGeom.mjGEOM_ARROW, width, start, end)


def _ball(scene: Any, where: np.ndarray, radius: float, rgba: tuple[float, ...]) -> None:
    if (g := _new_geom(scene)) is None:
        return
    mujoco.mjv_initGeom(g, mujoco.mjtGeom.mjGEOM_SPHERE, np.full(3, radius), where,
                        np.eye(3).flatten(), np.array(rgba, dtype=np.float32))


def _disc(scene: Any, where: np.ndarray, rgba: tuple[float, ...]) -> None:
    if (g := _new_geom(scene)) is None:
        return
    mujoco.mjv_initGeom(g, mujoco.mjtGeom.mjGEOM_CYLINDER, np.array([0.12, 0.006, 0.0]), where,
                        np.eye(3).flatten(), np.array(rgba, dtype=np.float32))
