"""bench/fear_recipes.py rebuilds a run's interaction stream from its checkpoints exactly."""

from __future__ import annotations

import csv
from collections.abc import Callable
from pathlib import Path
from types import ModuleType

import torch

from deimos.tasks.commands import task_goal_space


def test_stream_holds_each_iterations_new_interactions_and_replay_scores_them(
        tmp_path: Path, load_bench: Callable[[str], ModuleType],
        tiny_fear_run: Callable[..., Path]) -> None:
    out = tiny_fear_run(tmp_path / "run")
    bench = load_bench("fear_recipes")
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
    aucs = bench.replay(chunks, task_goal_space("quad"), chunks[0][1]["states"].shape[1],
                        min_samples=4)
    assert all(0.0 <= v <= 1.0 for v in aucs.values())
    assert set(aucs) <= set(iterations)
