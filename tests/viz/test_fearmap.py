"""Fear maps: their ranking against a known truth, a real checkpoint's map, the report's figure."""

from __future__ import annotations

import csv
import shutil
from pathlib import Path

import pytest
import torch
from scipy.stats import spearmanr

from deimos.cli import main
from deimos.goals.director import Director
from deimos.goals.samplers.registry import make_sampler
from deimos.synthetic import CrashWorldConfig, SyntheticCrashWorld, crash_probability
from deimos.viz.fearmap import FearMapConfig, checkpoint_maps, fear_map, write_fear_maps

FIXTURE = Path(__file__).parents[1] / "study" / "fixtures" / "tiny_study"


def _truth(m, state: torch.Tensor, cfg: CrashWorldConfig) -> torch.Tensor:  # type: ignore[no-untyped-def]
    gy, gx = torch.meshgrid(torch.tensor(m.ys), torch.tensor(m.xs), indexing="ij")
    goals = torch.stack([gx, gy, torch.zeros_like(gx)], dim=-1)  # g'_2 at the centre, as mapped
    return crash_probability(state, goals, cfg)


def test_on_the_synthetic_crash_world_the_fear_map_ranks_goals_as_the_truth() -> None:
    # The world's crash probability sigmoid(8 (|g'_0| + 0.6 s_0 - 1)) is known. Bar 0.8 for the
    # Spearman correlation of the map with it, over maps at a smooth (s_0 = 0.1) and a rough
    # (0.9) state together: trained 20 iterations, seeds 0-2 gave 0.95-0.99 per state; an
    # untrained network gives |rho| < 0.2; a map that got the danger's symmetry wrong (rising
    # with g'_0 instead of |g'_0|) would give about 0. The bar tells these apart with margin.
    cfg = CrashWorldConfig(num_envs=128, goal_period_steps=10, episode_steps=60)
    space = SyntheticCrashWorld.make_space(cfg.goal_dim)
    trained = make_sampler("deimos", space, cfg.state_dim, seed=0)
    untrained = make_sampler("deimos", space, cfg.state_dim, seed=0)
    director = Director(trained, cfg.num_envs, cfg.goal_period_steps)
    world = SyntheticCrashWorld(director, cfg, seed=0)
    for _ in range(20):
        for _ in range(24):
            world.step()
        director.update()
    rho = {}
    for name, sampler in (("trained", trained), ("untrained", untrained)):
        fear, truth = [], []
        for roughness in (0.1, 0.9):
            state = torch.tensor([roughness, 0.0, 0.0, 0.0])
            m = fear_map(sampler, state, torch.zeros(3), (0, 1), resolution=21)
            assert m.fear.shape == (21, 21) and m.xs[0] == -1.0 and m.ys[-1] == 1.0
            fear.append(torch.as_tensor(m.fear).flatten())
            truth.append(_truth(m, state, cfg).flatten())
            assert m.threshold == 0.5 and m.cut is not None and (m.cut == m.fear).all()
        rho[name] = spearmanr(torch.cat(fear), torch.cat(truth)).statistic
    assert rho["trained"] > 0.8, rho
    assert abs(rho["untrained"]) < 0.8, rho


def test_the_map_of_a_real_checkpoint_shows_its_buffer_auc(tiny_run: Path,
                                                           tmp_path: Path) -> None:
    cfg = FearMapConfig(checkpoint=str(tiny_run), out=str(tmp_path / "maps.png"), resolution=5,
                        rollout_seconds=0.6, max_checkpoints=2)
    row = checkpoint_maps(tiny_run / "checkpoints" / "model_4.pt", cfg)
    assert row.warm and len(row.maps) == 4
    drawn = [m for m in row.maps if not isinstance(m, str)]
    assert drawn and all(m.fear.shape == (5, 5) and ((0 <= m.fear) & (m.fear <= 1)).all()
                         for m in drawn)
    assert drawn[0].title.startswith("standing, flat ground")
    # The AUC beside the map is the one training logged at that iteration: the same network
    # on the same FIFO, both saved in the checkpoint.
    with (tiny_run / "progress.csv").open() as f:
        logged = {int(r["iteration"]): r["sampler/buffer_auc"] for r in csv.DictReader(f)}
    assert row.auc == pytest.approx(float(logged[4]), abs=1e-6)
    path = write_fear_maps(cfg)  # the run directory: model_0 and model_5
    assert path.stat().st_size > 10_000 and path.read_bytes()[:4] == b"\x89PNG"


def test_fear_map_cli_names_bad_input(tiny_run: Path, tmp_path: Path) -> None:
    ckpt = str(tiny_run / "checkpoints" / "model_5.pt")
    with pytest.raises(SystemExit, match="does not exist"):
        main(["fear-map", "--checkpoint", str(tmp_path / "none")])
    with pytest.raises(SystemExit, match=r"--dims vx,speed: need two different goal dims"):
        main(["fear-map", "--checkpoint", ckpt, "--dims", "vx,speed",
              "--out", str(tmp_path / "m.png")])
    uniform = tmp_path / "uniform"
    (uniform / "checkpoints").mkdir(parents=True)
    shutil.copy(ckpt, uniform / "checkpoints" / "model_5.pt")
    config = (tiny_run / "config.json").read_text().replace('"sampler": "deimos"',
                                                             '"sampler": "uniform"')
    (uniform / "config.json").write_text(config)
    with pytest.raises(SystemExit, match="'uniform' run: a fear map needs a fear network"):
        main(["fear-map", "--checkpoint", str(uniform)])
    assert not (tmp_path / "m.png").exists()


def test_the_report_has_a_fear_map_figure_only_where_runs_kept_checkpoints(
        tiny_run: Path, tmp_path: Path) -> None:
    from deimos.study.report import write_report

    study = tmp_path / "study"
    shutil.copytree(FIXTURE, study)
    assert "Fear maps" not in write_report(study).read_text()  # no checkpoints: no section
    assert not list(study.glob("fear_maps_*.png"))
    shutil.copytree(tiny_run / "checkpoints", study / "deimos" / "seed1" / "checkpoints")
    shutil.copy(tiny_run / "config.json", study / "deimos" / "seed1" / "config.json")
    report = write_report(study).read_text()
    assert "## Fear maps over training" in report
    assert "deimos, seed 1:" in report and "![fear_maps_deimos.png](fear_maps_deimos.png)" in report
    assert (study / "fear_maps_deimos.png").stat().st_size > 10_000
