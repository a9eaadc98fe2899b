"""bench/fear_recipes.py rebuilds a run's interaction stream from its checkpoints exactly."""

from __future__ import annotations

import csv
import importlib.util
from pathlib import Path

import torch

from deimos.train import EvalConfig, PPOConfig, TrainConfig, train

BENCH = Path(__file__).parents[2] / "bench" / "fear_recipes.py"


def _bench():
    spec = importlib.util.spec_from_file_location("fear_recipes", BENCH)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_stream_holds_each_iterations_new_interactions_and_replay_scores_them(
        tmp_path: Path) -> None:
    # Short goal periods so interactions close every iteration; a FIFO of 64 so that some
    # 2-iteration windows hold more than it keeps (their oldest part must be skipped, not
    # misattributed); checkpoints every 2 iterations.
    out = tmp_path / "run"
    train(TrainConfig(task="quad", sampler="deimos", num_envs=16, steps=16 * 8 * 8,
                      goal_period=0.1, out=str(out), checkpoint_every=2, eval_every=0,
                      eval_tail=0, final_eval_factor=0, progress=False,
                      ppo=PPOConfig(num_steps_per_env=8, actor_hidden_dims=(16,),
                                    critic_hidden_dims=(16,)),
                      sampler_kwargs={"min_samples": 4, "buffer_size": 64},
                      eval=EvalConfig(env_steps=64, num_envs=4)))
    bench = _bench()
    chunks = bench.stream(out)
    rows = {int(r["iteration"]): int(float(r["sampler/new_labelled"] or 0))
            for r in csv.DictReader((out / "progress.csv").open())}
    iterations = [it for it, _ in chunks]
    assert iterations == sorted(iterations) and len(set(iterations)) == len(iterations)
    assert iterations, "some iterations must be rebuilt"
    for it, chunk in chunks:
        assert chunk["labels"].numel() == rows[it]  # exactly that iteration's newcomers
    # The newest chunk is the end of the last checkpoint's FIFO.
    last = torch.load(sorted((out / "checkpoints").glob("model_*.pt"),
                             key=lambda p: int(p.stem.split("_")[1]))[-1],
                      weights_only=False)["infos"]["director"]["sampler"]["buffer"]
    n = chunks[-1][1]["labels"].numel()
    assert torch.equal(chunks[-1][1]["states"], last["states"][-n:])
    aucs = bench.replay(chunks, chunks[0][1]["states"].shape[1], min_samples=4)
    assert all(0.0 <= v <= 1.0 for v in aucs.values())
    assert set(aucs) <= set(iterations)
