"""bench/fear_choices.py prints what a learned sampler's rule chooses, per checkpoint."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from types import ModuleType

import pytest
import torch


def test_prints_chosen_against_candidates_per_warm_checkpoint(
        tmp_path: Path, run_bench: Callable[..., list[str]],
        tiny_fear_run: Callable[..., Path]) -> None:
    out = tiny_fear_run(tmp_path / "run")
    lines = run_bench("fear_choices", out, "--quick")
    assert lines[2].split("|")[1].split() == ["vx", "vy", "yaw_rate"]  # quad's goal dims
    rows = [[cell.split() for cell in line.split("|")] for line in lines[3:]]
    assert 1 <= len(rows) <= 2                                        # --quick: 2 at most
    saved = {int(p.stem.split("_")[1]) for p in (out / "checkpoints").glob("model_*.pt")}
    for it, size, jump, speed in rows:
        assert int(it[0]) in saved
        for cell in (*size, *jump, *speed):
            chosen, candidates = (float(v) for v in cell.split("/"))
            assert 0 <= chosen <= 2 and 0 <= candidates <= 2
        # 128 uniform candidates per decision: their mean |g| is close to 1/2.
        assert all(abs(float(c.split("/")[1]) - 0.5) < 0.05 for c in size)
    (out / "config.json").write_text((out / "config.json").read_text().replace(
        '"sampler": "deimos"', '"sampler": "uniform"'))
    with pytest.raises(SystemExit, match="ran 'uniform'"):
        run_bench("fear_choices", out, "--quick")


def test_canonical_chooses_the_argmax(load_bench: Callable[[str], ModuleType]) -> None:
    # The rule is the sampler's own: deimos-canonical's choice is each row's most feared one.
    from deimos import GoalSpace, make_sampler

    bench = load_bench("fear_choices")
    sampler = make_sampler("deimos-canonical", GoalSpace.symmetric(2), 3, seed=0,
                           num_candidates=8)
    sampler.warm = True
    gen = torch.Generator().manual_seed(2)
    states, goals = torch.randn(5, 3, generator=gen), torch.zeros(5, 2)
    chosen, cands = bench.choices(sampler, states, goals, gen)
    scores = sampler.scores(states, goals, cands)
    want = cands[torch.arange(5), scores.argmax(dim=1)]
    assert torch.equal(chosen, want)
