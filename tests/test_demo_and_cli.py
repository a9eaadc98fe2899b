import math

import pytest
import torch

import deimos
from deimos.cli import main
from deimos.demo import LEGEND, run_selector_demo
from deimos.synthetic import CrashWorldConfig, SyntheticCrashWorld, crash_probability

SMALL = CrashWorldConfig(num_envs=32, goal_period_steps=5, episode_steps=30)


def test_crash_probability_matches_hand_computation() -> None:
    cfg = CrashWorldConfig()
    states = torch.tensor([[0.5, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0]])
    goals = torch.tensor([[0.7, 0.0, 0.0], [-0.2, 0.9, 0.9]])
    # danger = |g0| + 0.6 s0 - 1 -> 0.7 + 0.3 - 1 = 0 and 0.2 - 1 = -0.8
    expected = torch.tensor([0.5, 1 / (1 + math.exp(8 * 0.8))])
    torch.testing.assert_close(crash_probability(states, goals, cfg), expected)


def test_world_realises_the_crash_probability_within_t() -> None:
    # With a uniform director the empirical crash fraction of labelled windows must match the
    # mean true p of the goals chosen (hazard is constant over the window).
    cfg = CrashWorldConfig(num_envs=256, goal_period_steps=5, episode_steps=10_000)
    space = SyntheticCrashWorld.make_space(cfg.goal_dim)
    director = deimos.Director(deimos.make_sampler("uniform", space, cfg.state_dim), 256, 5)
    world = SyntheticCrashWorld(director, cfg, seed=3)
    for _ in range(200):
        world.step()
    stats = director.update()
    p_mean = float(torch.cat(world.chosen_p).mean())
    assert stats["director/censored"] == 0
    assert abs(stats["director/crash_fraction"] - p_mean) < 0.02


def test_world_rejects_a_mismatched_director() -> None:
    space = SyntheticCrashWorld.make_space(3)
    director = deimos.Director(deimos.make_sampler("uniform", space, 4), 8, 5)
    with pytest.raises(ValueError, match="num_envs=8"):
        SyntheticCrashWorld(director, SMALL)


def test_make_space_groups() -> None:
    assert SyntheticCrashWorld.make_space(3).groups == {"base": [0, 1], "arm": [2]}
    assert SyntheticCrashWorld.make_space(1).groups == {"base": [0]}


def test_selector_demo_orders_samplers_by_danger() -> None:
    cfg = CrashWorldConfig(num_envs=64, goal_period_steps=5, episode_steps=30)
    rows = run_selector_demo(["uniform", "deimos-canonical", "deimos"], iterations=20,
                             steps_per_iteration=24, cfg=cfg, seed=1)
    by = {r.sampler: r for r in rows}
    assert [r.sampler for r in rows] == ["uniform", "deimos-canonical", "deimos"]
    assert abs(by["uniform"].goal_spread - 1.0) < 0.1
    assert by["uniform"].fear_auc is None
    assert by["uniform"].warm_iteration == 0
    # Warm within the first half, so the measured half is chosen by the fear network.
    assert 1 <= by["deimos"].warm_iteration <= 10
    assert 1 <= by["deimos-canonical"].warm_iteration <= 10
    # Learned directors choose goals that are truly more dangerous than uniform ones (measured
    # p: uniform 0.27, deimos 0.56, canonical 0.78); canonical is narrower than uniform, deimos
    # is not (spread 0.68 vs 1.08); deimos' fear ranks true crashes with AUC 0.90.
    p = {name: r.chosen_crash_probability for name, r in by.items()}
    assert p["deimos-canonical"] > p["deimos"] + 0.1 > p["uniform"] + 0.25
    assert by["deimos-canonical"].goal_spread < 0.85 < by["deimos"].goal_spread
    assert by["deimos"].fear_auc is not None and by["deimos"].fear_auc > 0.8


def test_selector_demo_is_reproducible() -> None:
    a = run_selector_demo(["deimos"], iterations=4, cfg=SMALL, seed=5)
    b = run_selector_demo(["deimos"], iterations=4, cfg=SMALL, seed=5)
    assert a == b


def test_selector_demo_needs_two_iterations() -> None:
    with pytest.raises(ValueError, match="iterations=1"):
        run_selector_demo(["uniform"], iterations=1, cfg=SMALL)


def test_cli_demo_prints_a_table(capsys: pytest.CaptureFixture[str]) -> None:
    main(["selector-demo", "--iterations", "4", "--num-envs", "16", "--samplers", "uniform,deimos"])
    out = capsys.readouterr().out
    assert "uniform" in out and "deimos" in out and "fear AUC" in out


def test_cli_demo_rejects_unknown_sampler() -> None:
    with pytest.raises(SystemExit, match="bogus"):
        main(["selector-demo", "--samplers", "uniform,bogus"])


def test_cli_lists_all_samplers(capsys: pytest.CaptureFixture[str]) -> None:
    main(["samplers"])
    out = capsys.readouterr().out
    for name in deimos.SAMPLERS:
        assert name in out
    assert "threshold=0.5" in out


def test_the_demo_legend_reads_every_registered_sampler() -> None:
    for name in deimos.SAMPLERS:
        assert name.removeprefix("deimos-") in LEGEND, name
