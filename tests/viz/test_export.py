"""`deimos export`: JIT and ONNX give the checkpoint's actions; policy.json rebuilds the input."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import torch

from deimos import GoalSpace
from deimos.cli import main
from deimos.tasks import evaluation_overrides, make_env
from deimos.tasks.models import robot_spec
from deimos.train import load_policy


def _real_observations(checkpoint: Path, steps: int = 20) -> torch.Tensor:
    """Observations met by the checkpoint's policy on the medium preset (8 envs)."""
    env = make_env("quad-arm", 8, terrain="medium", goal_period=0.1, **evaluation_overrides())
    policy, obs, seen = load_policy(checkpoint), env.get_observations()["policy"], []
    with torch.inference_mode():
        for _ in range(steps):
            obs = env.step(policy(obs))[0]["policy"]
            seen.append(obs.clone())
    return torch.cat(seen[::5])


def test_jit_and_onnx_give_the_checkpoints_actions_on_real_observations(
        tiny_run: Path, tmp_path: Path) -> None:
    ckpt = tiny_run / "checkpoints" / "model_5.pt"
    obs = _real_observations(ckpt)
    with torch.inference_mode():
        expected = load_policy(ckpt)(obs)
    main(["export", "--checkpoint", str(ckpt), "--out", str(tmp_path / "jit")])
    jit = torch.jit.load(str(tmp_path / "jit" / "policy.pt"))
    assert torch.allclose(jit(obs), expected, atol=1e-6)
    ort = pytest.importorskip("onnxruntime")
    main(["export", "--checkpoint", str(ckpt), "--format", "onnx", "--out", str(tmp_path / "o")])
    assert sorted(p.name for p in (tmp_path / "o").iterdir()) == ["policy.json", "policy.onnx"]
    session = ort.InferenceSession(str(tmp_path / "o" / "policy.onnx"))
    # rsl_rl exports the graph with a batch of one: row by row.
    actions = np.concatenate([session.run(None, {"obs": row[None].numpy()})[0] for row in obs])
    assert np.allclose(actions, expected.numpy(), atol=1e-5)
    assert json.loads((tmp_path / "o" / "policy.json").read_text())["format"] == "onnx"


def test_policy_json_rebuilds_the_observation_blocks_from_the_raw_state(
        tiny_run: Path, tmp_path: Path) -> None:
    main(["export", "--checkpoint", str(tiny_run / "checkpoints" / "model_5.pt"), "--out",
          str(tmp_path)])
    meta = json.loads((tmp_path / "policy.json").read_text())
    env = make_env("quad-arm", 3, terrain="medium", **evaluation_overrides())
    blocks = {b["name"]: b for b in meta["observation"]["blocks"]}
    assert [b["start"] for b in meta["observation"]["blocks"]] == list(
        np.cumsum([0] + [b["size"] for b in meta["observation"]["blocks"]])[:-1])
    assert meta["observation"]["size"] == env.num_obs == 252
    # The tiny run is task v1's: one action scale, 0.25, and legged_gym's leg gains.
    assert meta["control_dt"] == pytest.approx(0.02) and meta["action"]["scale"] == 0.25
    assert meta["action"]["kp"][:12] == [20.0] * 12
    assert meta["action"]["default_joint_positions"] == robot_spec("quad-arm").default_pos.tolist()
    space = GoalSpace.from_dict(meta["goal_space"])
    assert space.names == env.goal_space.names and torch.equal(space.high, env.goal_space.high)
    assert meta["iteration"] == 5
    # Rebuild three blocks from the simulator's state with policy.json alone.
    obs = env.get_observations()["policy"].numpy()
    qpos, qvel = env.sim.qpos, env.sim.qvel

    def block(name: str) -> np.ndarray:
        b = blocks[name]
        return obs[:, b["start"]:b["start"] + b["size"]]

    q0 = np.array(meta["action"]["default_joint_positions"])
    assert np.allclose(block("dof_pos"), (qpos[:, 7:] - q0) * blocks["dof_pos"]["scale"],
                       atol=1e-6)
    assert np.allclose(block("dof_vel"), qvel[:, 6:] * blocks["dof_vel"]["scale"], atol=1e-6)
    cmd = env.director.goals.numpy() * meta["commands"]["gain"] + meta["commands"]["offset"]
    assert np.allclose(block("commands"), cmd * np.array(blocks["commands"]["scale"]), atol=1e-6)
