import json
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path

import pytest

import deimos.study.grid.runner as runner_mod
from deimos.cli import main
from deimos.study import StudyConfig, parse_seeds, run_study
from deimos.train import EvalConfig, PPOConfig, TrainConfig

TINY_RUN = {"task": "quad", "num_envs": 8, "steps": 8 * 8 * 2, "checkpoint_every": 1,
        "eval_every": 0, "eval_tail": 0, "final_eval_factor": 0, "progress": False,
        "ppo": PPOConfig(num_steps_per_env=8, actor_hidden_dims=(16,),
                                          critic_hidden_dims=(16,), num_learning_epochs=1,
                                          num_mini_batches=1),
        "eval": EvalConfig(env_steps=4 * 30, num_envs=4, cells=(("easy", 0.5),))}


def study(out: Path, **kw) -> StudyConfig:  # type: ignore[no-untyped-def]
    return StudyConfig(**{"samplers": ("uniform", "deimos"), "seeds": (0, 1), "out": str(out),
                          "train": TrainConfig(**TINY_RUN), **kw})


def test_parse_seeds() -> None:
    assert parse_seeds("0-3") == (0, 1, 2, 3)
    assert parse_seeds("0,3,7") == (0, 3, 7)
    assert parse_seeds("0-1,10") == (0, 1, 10)
    for bad in ("", "a", "1-x", "0,0", "-1"):
        with pytest.raises(ValueError, match="seeds"):
            parse_seeds(bad)


def test_two_by_two_study_then_rerun_skips_everything(tmp_path: Path) -> None:
    out = tmp_path / "s"
    result = run_study(study(out), report=lambda _m: None)
    assert sorted(result["done"]) == [("deimos", 0), ("deimos", 1), ("uniform", 0), ("uniform", 1)]
    for sampler in ("uniform", "deimos"):
        for seed in (0, 1):
            run = out / sampler / f"seed{seed}"
            assert (run / "done.json").exists() and (run / "progress.csv").exists()
            assert json.loads((run / "config.json").read_text())["seed"] == seed
    again = run_study(study(out), report=lambda _m: None)
    assert again["done"] == [] and len(again["skipped"]) == 4


def test_interrupted_study_resumes_without_losing_work(tmp_path: Path, monkeypatch) -> None:  # type: ignore[no-untyped-def]
    out = tmp_path / "s"
    real_train = runner_mod.train
    calls = []

    def killed_midway(cfg):  # type: ignore[no-untyped-def]
        calls.append(cfg.sampler)
        if len(calls) == 2:  # the second run is killed after its first iteration
            real_train(type(cfg)(**{**cfg.__dict__, "steps": 8 * 8}))
            raise KeyboardInterrupt
        return real_train(cfg)
    monkeypatch.setattr(runner_mod, "train", killed_midway)
    with pytest.raises(KeyboardInterrupt):
        run_study(study(out, seeds=(0,)), report=lambda _m: None)
    first, second = out / "uniform" / "seed0", out / "deimos" / "seed0"
    assert (first / "done.json").exists() and not (second / "done.json").exists()
    assert (second / "checkpoints" / "model_0.pt").exists()
    monkeypatch.setattr(runner_mod, "train", real_train)
    result = run_study(study(out, seeds=(0,)), report=lambda _m: None)
    assert result["skipped"] == [("uniform", 0)] and result["done"] == [("deimos", 0)]
    iterations = [line.split(",")[0] for line in
                  (second / "progress.csv").read_text().splitlines()[1:]]
    assert iterations == ["0", "1"]  # resumed at iteration 1, nothing redone or lost


def test_failing_run_is_retried_once_and_recorded(tmp_path: Path, monkeypatch) -> None:  # type: ignore[no-untyped-def]
    out = tmp_path / "s"
    real_train = runner_mod.train
    attempts = []

    def flaky(cfg):  # type: ignore[no-untyped-def]
        if cfg.sampler == "deimos":
            attempts.append(cfg.seed)
            raise RuntimeError("simulated crash of a run")
        return real_train(cfg)
    monkeypatch.setattr(runner_mod, "train", flaky)
    messages: list[str] = []
    result = run_study(study(out, seeds=(0,)), report=messages.append)
    assert attempts == [0, 0]  # tried, then retried once
    assert result["done"] == [("uniform", 0)] and result["failed"] == [("deimos", 0)]
    failure = json.loads((out / "failures.jsonl").read_text().splitlines()[0])
    assert failure["sampler"] == "deimos" and "simulated crash" in failure["error"]
    assert any("attempt 2 failed" in m for m in messages)


def test_study_cli_validates_input(tmp_path: Path, cli_error: Callable[[], str]) -> None:
    for words, named in ((["--samplers", "uniform,bogus"], "unknown sampler(s) ['bogus']"),
                         (["--seeds", "x"], "seeds 'x': 'x' is not an int"),
                         (["--backend", "slurm"], "backend='slurm'"),
                         (["--samplers", "uniform,d2=deimos", "--sampler-args",
                           "deimos:threshold=0.3"], "'deimos', which is not in the study's "
                                                    "methods ['uniform', 'd2']")):
        with pytest.raises(SystemExit) as info:
            main(["study", *words, "--out", str(tmp_path)])
        assert named in f"{info.value} {cli_error()}"
    assert not any(tmp_path.iterdir())


def test_two_run_study_on_a_local_ray(tmp_path: Path) -> None:
    ray = pytest.importorskip("ray")
    out = tmp_path / "ray"
    try:
        result = run_study(study(out, samplers=("uniform",), backend="ray", workers=2),
                           report=lambda _m: None)
    finally:
        ray.shutdown()
    assert sorted(result["done"]) == [("uniform", 0), ("uniform", 1)]
    assert (out / "uniform" / "seed1" / "done.json").exists()


def test_study_overrides_reach_every_runs_config(tmp_path: Path) -> None:
    out = tmp_path / "s"
    base = TrainConfig(**{**TINY_RUN, "ppo": replace(TINY_RUN["ppo"], gamma=0.995),
                          "reward_scales": {"orientation": -2.5}})
    cfg = study(out, train=base, sampler_args={"deimos": {"threshold": 0.3, "min_samples": 4}})
    run_study(cfg, report=lambda _m: None)
    for sampler in ("uniform", "deimos"):
        for seed in (0, 1):
            config = json.loads((out / sampler / f"seed{seed}" / "config.json").read_text())
            assert (config["sampler"], config["seed"]) == (sampler, seed)
            assert config["ppo"]["gamma"] == 0.995
            assert config["reward_scales"] == {"orientation": -2.5}
            assert config["eval"]["cells"] == [["easy", 0.5]]
            assert config["sampler_kwargs"] == ({"threshold": 0.3, "min_samples": 4}
                                                if sampler == "deimos" else {})
            assert config["code"]["torch"]


def test_sampler_args_are_checked_before_any_run(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="'cl', which is not in the study"):
        study(tmp_path, sampler_args={"cl": {"step": 0.2}})
    with pytest.raises(ValueError, match=r"\['thresold'\] for sampler 'deimos'"):
        study(tmp_path, sampler_args={"deimos": {"thresold": 0.2}})
    assert not any(tmp_path.iterdir())


def test_a_sweep_labels_variants_of_one_sampler_as_their_own_methods(tmp_path: Path) -> None:
    # Two thresholds of deimos in one study: each label is a directory, each run trains deimos
    # with its own hyper-parameters, and the variant's seed matches the paper method's seed.
    out = tmp_path / "sweep"
    cfg = study(out, samplers=("deimos", "deimos-tau0.3=deimos"), seeds=(0,),
                sampler_args={"deimos-tau0.3": {"threshold": 0.3}})
    assert cfg.methods == [("deimos", "deimos"), ("deimos-tau0.3", "deimos")]
    messages: list[str] = []
    result = run_study(cfg, report=messages.append)
    assert sorted(result["done"]) == [("deimos", 0), ("deimos-tau0.3", 0)]
    assert any("deimos-tau0.3 seed 0 -> " in m for m in messages)
    for method, kwargs in (("deimos", {}), ("deimos-tau0.3", {"threshold": 0.3})):
        config = json.loads((out / method / "seed0" / "config.json").read_text())
        assert (config["sampler"], config["seed"], config["sampler_kwargs"]) == (
            "deimos", 0, kwargs)
    assert sorted(p.name for p in out.iterdir() if p.is_dir()) == ["deimos", "deimos-tau0.3"]


def test_method_labels_are_checked_before_any_run(tmp_path: Path) -> None:
    for samplers, args, named in (
            (("uniform", "cl=deimos"), {}, "'cl' is the name of another sampler"),
            (("uniform", "../up=deimos"), {}, "its label '../up' must be a directory name"),
            (("deimos", "deimos=deimos"), {}, r"method\(s\) \['deimos'\] named twice"),
            (("uniform", "d2=nope"), {}, r"unknown sampler\(s\) \['nope'\]"),
            (("uniform", "d2=deimos"), {"deimos": {"threshold": 0.3}},
             "'deimos', which is not in the study's methods"),
            (("uniform", "d2=deimos"), {"d2": {"step": 0.3}},
             r"\['step'\] for sampler 'deimos' \(method 'd2'\)"),
            (("uniform", "failures.jsonl=deimos"), {}, "not ending like the study's files"),
            (("uniform", "d2="), {}, "'d2=': no sampler after '='"),
            (("Deimos-x=deimos", "deimos-x=deimos"), {}, "labels differing only in case")):
        with pytest.raises(ValueError, match=named):
            study(tmp_path, samplers=samplers, sampler_args=args)


def _files_without_time_and_out(run: Path) -> dict[str, object]:
    lines = (run / "progress.csv").read_text().splitlines()
    col = lines[0].split(",").index("time")
    config = json.loads((run / "config.json").read_text())
    config.pop("out")
    return {"progress": [[v for i, v in enumerate(line.split(",")) if i != col]
                         for line in lines],
            "eval": (run / "eval.jsonl").read_text(), "config": config}


def test_two_workers_write_the_same_runs_as_one(tmp_path: Path) -> None:
    # The thread count is part of a run's configuration (torch's reductions depend on it);
    # with it fixed, how many runs go at once changes nothing in what they write.
    base = TrainConfig(**{**TINY_RUN, "threads": 1, "eval_tail": 2})
    one = run_study(study(tmp_path / "w1", train=base), report=lambda _m: None)
    two = run_study(study(tmp_path / "w2", train=base, workers=2), report=lambda _m: None)
    assert sorted(one["done"]) == sorted(two["done"]) and len(two["done"]) == 4
    for run in sorted((tmp_path / "w1").glob("*/seed*")):
        twin = tmp_path / "w2" / run.relative_to(tmp_path / "w1")
        assert (twin / "done.json").exists()
        assert _files_without_time_and_out(run) == _files_without_time_and_out(twin)


def test_study_cli_takes_what_train_takes(tmp_path: Path) -> None:
    out = tmp_path / "cli"
    main(["study", "--train.task", "quad", "--samplers", "deimos,deimos-tau0.5=deimos",
          "--seeds", "0",
          "--train.num-envs", "8", "--train.steps", "64", "--train.eval-every", "0",
          "--train.eval-tail", "0", "--train.final-eval-factor", "0",
          "--train.ppo.num-steps-per-env", "8", "--train.ppo.actor-hidden-dims", "16",
          "--train.ppo.critic-hidden-dims", "16",
          "--train.reward-scales", "orientation=-2.5", "--sampler-args", "deimos:threshold=0.3",
          "--out", str(out)])
    config = json.loads((out / "deimos" / "seed0" / "config.json").read_text())
    assert config["sampler_kwargs"] == {"threshold": 0.3}
    variant = json.loads((out / "deimos-tau0.5" / "seed0" / "config.json").read_text())
    assert (variant["sampler"], variant["sampler_kwargs"]) == ("deimos", {})  # its default τ
    assert config["ppo"]["actor_hidden_dims"] == [16]
    assert config["reward_scales"] == {"orientation": -2.5}
    with pytest.raises(SystemExit, match="sampler:k=v"):
        main(["study", "--sampler-args", "threshold=0.3", "--out", str(tmp_path / "x")])


def test_collect_copies_finished_runs_with_their_policy_and_skips_the_rest(tmp_path: Path) -> None:
    out, dest = tmp_path / "s", tmp_path / "results"
    base = TrainConfig(**{**TINY_RUN, "eval_tail": 2, "final_eval_factor": 2})
    run_study(study(out, train=base, seeds=(0,)), report=lambda _m: None)
    (out / "deimos" / "seed0" / "done.json").unlink()  # as if still running
    main(["collect", str(out), "--out", str(dest)])
    run = dest / "uniform" / "seed0"
    assert sorted(p.name for p in run.iterdir()) == [
        "config.json", "done.json", "eval.jsonl", "final_eval.jsonl", "policy.pt",
        "progress.csv"]
    assert (run / "eval.jsonl").read_bytes() == (out / "uniform/seed0/eval.jsonl").read_bytes()
    import torch

    from deimos.tasks import make_env
    env = make_env("quad", 1)
    policy = torch.jit.load(str(run / "policy.pt"))
    assert policy(torch.zeros(3, env.num_obs)).shape == (3, env.num_actions)
    assert not (dest / "deimos").exists()
    from deimos.study.grid.collect import collect_results
    assert collect_results(out, dest, report=lambda _m: None) == []  # collected once
    with pytest.raises(SystemExit, match="does not exist"):
        main(["collect", str(tmp_path / "nope"), "--out", str(dest)])


def test_finished_runs_with_other_settings_are_refused_not_skipped(tmp_path: Path) -> None:
    out = tmp_path / "s"
    first = study(out, samplers=("uniform",), seeds=(0,))
    run_study(first, report=lambda _m: None)
    config = out / "uniform" / "seed0" / "config.json"
    before = config.read_text()
    longer = replace(first, train=replace(first.train, steps=2 * first.train.steps))
    with pytest.raises(ValueError, match=r"1 finished run\(s\).*uniform seed 0 \(steps: 128 in "
                                         r"config.json, 256 now\)"):
        run_study(longer, report=lambda _m: None)
    other = replace(first, train=replace(first.train, ppo=replace(first.train.ppo, gamma=0.9)))
    with pytest.raises(ValueError, match=r"uniform seed 0 \(ppo: .*'gamma': 0.99.*'gamma': 0.9"):
        run_study(other, report=lambda _m: None)
    assert config.read_text() == before  # nothing was trained or written
    # How a run ran may differ (threads, progress); --train.override skips the others, saying so.
    same = replace(first, train=replace(first.train, threads=1, progress=True))
    assert run_study(same, report=lambda _m: None)["skipped"] == [("uniform", 0)]
    messages: list[str] = []
    forced = replace(longer, train=replace(longer.train, override=True))
    assert run_study(forced, report=messages.append)["skipped"] == [("uniform", 0)]
    assert any("override: skipping 1 finished run(s)" in m and "steps" in m for m in messages)
    config.write_text("{not json")
    with pytest.raises(ValueError, match=r"config\.json cannot be read.*uniform seed 0"):
        run_study(first, report=lambda _m: None)
