"""``deimos export``: a checkpoint's deterministic policy for deployment, with what it expects.

The network comes from rsl_rl's exporters (``OnPolicyRunner.export_policy_to_jit`` / ``_onnx``:
observation normaliser, MLP, mean action). What the network does not carry goes into
``policy.json`` beside it (:func:`policy_metadata`): how to build the observation (block order,
widths, scales, offsets), how an action becomes a joint target, the control period and the goal
space. A deployment that follows it needs neither this package nor rsl_rl.
"""

from __future__ import annotations

import contextlib
import json
import logging
import tempfile
import warnings
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import torch

from deimos.atomic import write_atomic, write_text_atomic

__all__ = ["FORMATS", "ExportArgs", "export_bundle", "export_policy", "policy_metadata"]

FORMATS = {"jit": "policy.pt", "onnx": "policy.onnx"}
"""Export format -> the file name written into the output folder."""


@dataclass(frozen=True)
class ExportArgs:
    """Write a checkpoint's deterministic policy and a policy.json, to deploy without this package.

    policy.json holds what the network does not: the observation layout and scales, the action
    scale and default joint positions, the control dt and the goal space.
    """

    checkpoint: str
    """A model_<it>.pt inside a run's checkpoints/ folder."""
    format: str = "jit"
    """jit (TorchScript: torch.jit.load(DIR/policy.pt)(obs)) or onnx (DIR/policy.onnx, input
    obs, output actions, a batch of one; needs pip install 'deimos-rl[onnx]')."""
    out: str = "policy"
    """The folder that gets policy.pt or policy.onnx and policy.json."""

_BLOCK_MEANING = {
    "base_lin_vel": "base linear velocity in the base frame (m/s)",
    "base_ang_vel": "base angular velocity in the base frame (rad/s)",
    "projected_gravity": "unit gravity vector in the base frame",
    "commands": "the command (goal mapped to physical units, see commands)",
    "dof_pos": "joint positions minus default_joint_positions (rad)",
    "dof_vel": "joint velocities (rad/s)",
    "actions": "the previous action (the policy's last output, clipped)",
    "ee_pos": "end-effector position in the trunk frame (m)",
    "height_scan": "clip(base_z - 0.5 - ground_height, -1, 1) at height_scan points, x-major",
    "gait_clock": "sin, cos of 2 pi gait_clock_hz t, t the seconds since the episode began",
}


def export_policy(checkpoint: str | Path, path: str | Path, fmt: str = "jit") -> Path:
    """Write a checkpoint's deterministic actor to ``path`` (``obs (E, D) -> actions``).

    ``fmt`` is ``"jit"`` (TorchScript: ``torch.jit.load(path)(obs)``) or ``"onnx"`` (input
    ``obs``, output ``actions``; rsl_rl exports it with a batch of one). Written atomically;
    returns ``path``.
    """
    return _export(_runner(checkpoint), Path(path), fmt)


def export_bundle(checkpoint: str | Path, folder: str | Path,
                  fmt: str = "jit") -> tuple[Path, Path]:
    """Write ``policy.pt`` (or ``policy.onnx``) and ``policy.json`` into ``folder``."""
    checkpoint, folder = Path(checkpoint), Path(folder)
    runner = _runner(checkpoint)
    policy = _export(runner, folder / _file_name(fmt), fmt)
    meta = {"format": fmt, "file": policy.name, **policy_metadata(runner.env, checkpoint)}
    info = write_text_atomic(folder / "policy.json", json.dumps(meta, indent=2) + "\n")
    return policy, info


def policy_metadata(env: Any, checkpoint: str | Path | None = None) -> dict[str, Any]:
    """What a deployment needs besides the network, from a :class:`GoalTrackingEnv`.

    The observation is the concatenation of ``observation.blocks`` in order, each block its
    ``meaning`` times its ``scale`` (per element where a list); the whole vector is then clipped
    at ``± observation.clip``. The joint target of an action ``a`` is
    ``clip(a, ±action.clip) * action.scale + action.default_joint_positions``.
    """
    cfg, spec = env.cfg, env.spec
    cmd_scale = env.command_obs_scale.tolist()
    scales: dict[str, float | list[float]] = {
        "base_lin_vel": cfg.lin_vel_scale, "base_ang_vel": cfg.ang_vel_scale,
        "projected_gravity": 1.0, "commands": cmd_scale, "dof_pos": cfg.dof_pos_scale,
        "dof_vel": cfg.dof_vel_scale, "actions": 1.0, "ee_pos": 1.0,
        "height_scan": cfg.height_scale, "gait_clock": 1.0}
    blocks, start = [], 0
    for name, width, _ in env.obs_layout:
        blocks.append({"name": name, "start": start, "size": width, "scale": scales[name],
                       "meaning": _BLOCK_MEANING[name]})
        start += width
    meta: dict[str, Any] = {
        "task": cfg.task,
        "observation": {"size": env.num_obs, "clip": cfg.clip_observations, "blocks": blocks},
        "commands": {
            "names": env.goal_space.names,
            "meaning": "command = goal * gain + offset: vx, vy (m/s) and yaw rate (rad/s) in "
                       "the base frame[, end-effector target (m) in the trunk frame]",
            **_command_map(env)},
        "height_scan": {"x": list(cfg.height_scan_x), "y": list(cfg.height_scan_y),
                        "frame": "base position, turned by the base's yaw"},
        "gait_clock_hz": cfg.gait_clock_hz,
        "action": {"size": env.num_actions,
                   "scale": spec.action_scale if isinstance(spec.action_scale, float)
                   else spec.action_scale.tolist(),
                   "clip": cfg.clip_actions, "joint_names": list(spec.joint_names),
                   "default_joint_positions": [float(q) for q in spec.default_pos],
                   "kp": spec.kp.tolist(), "kd": spec.kd.tolist(),
                   "torque_limit": spec.torque_limit.tolist()},
        "control_dt": cfg.control_dt,
        "goal_space": env.goal_space.to_dict(),
    }
    if checkpoint is not None:
        meta["checkpoint"] = str(checkpoint)
        meta["iteration"] = int(torch.load(checkpoint, map_location="cpu",
                                           weights_only=False).get("iter", -1))
    return meta


def _command_map(env: Any) -> dict[str, list[float]]:
    """``gain`` and ``offset`` of ``command = goal * gain + offset``, from the env's spaces."""
    unit = env.goal_space.to_dict()
    if unit["low"] != [-1.0] * len(unit["low"]) or unit["high"] != [1.0] * len(unit["high"]):
        raise ValueError("policy metadata expects the goals in [-1, 1]; the env's goal space "
                         f"is {env.goal_space}")
    box = env.command_space.to_dict()
    return {"gain": [(h - lo) / 2 for lo, h in zip(box["low"], box["high"], strict=True)],
            "offset": [(h + lo) / 2 for lo, h in zip(box["low"], box["high"], strict=True)]}


def _file_name(fmt: str) -> str:
    if fmt not in FORMATS:
        raise ValueError(f"unknown export format {fmt!r} (known: {', '.join(FORMATS)})")
    return FORMATS[fmt]


def _runner(checkpoint: str | Path) -> Any:
    from deimos.train.checkpoints import _checkpoint_runner

    return _checkpoint_runner(Path(checkpoint))


def _export(runner: Any, path: Path, fmt: str) -> Path:
    """Export ``runner``'s actor with rsl_rl's exporter for ``fmt``, atomically onto ``path``."""
    name = _file_name(fmt)
    path.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=path.parent) as tmp:
        if fmt == "jit":
            runner.export_policy_to_jit(tmp, name)
            write_atomic(path, lambda p: Path(tmp, name).replace(p))
        else:
            onnx = _onnx()
            with warnings.catch_warnings(), _quiet_logger("torch.onnx"):
                warnings.simplefilter("ignore")
                runner.export_policy_to_onnx(tmp, name)
            # torch writes the weights beside the graph (policy.onnx.data): inline them, so
            # that the one file is the whole policy.
            model = onnx.load(str(Path(tmp, name)))
            write_atomic(path, lambda p: onnx.save_model(model, str(p)))
    return path


def _onnx() -> Any:
    try:
        import onnx
        import onnxscript  # noqa: F401  (torch's ONNX exporter needs it)
    except ImportError:
        raise ValueError("ONNX export needs onnx and onnxscript: pip install "
                         "'deimos-rl[onnx]'") from None
    return onnx


@contextlib.contextmanager
def _quiet_logger(name: str) -> Iterator[None]:
    """Silence a logger's warnings for a block (torch's exporter reports skipped extras)."""
    logger = logging.getLogger(name)
    level = logger.level
    logger.setLevel(logging.ERROR)
    try:
        yield
    finally:
        logger.setLevel(level)
