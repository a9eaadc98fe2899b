"""tools/queue_plan.py picks the study queue's next runs: pairs, or one run alone near the end."""

from __future__ import annotations

import json
import math
import sys
from collections.abc import Callable
from pathlib import Path
from types import ModuleType

import pytest

Finish = Callable[..., None]


@pytest.fixture(scope="module")
def qp(load_tool: Callable[[str], ModuleType]) -> ModuleType:
    return load_tool("queue_plan")


def test_the_queue_holds_every_run_once_in_the_issues_order(qp: ModuleType) -> None:
    names = [(r.name, r.seed) for r in qp.QUEUE]
    assert len(names) == len(set(names)) == 4 * 3 + 2 * 10 + 2 * 3 + 2 * 5
    assert names[:4] == [("deimos-canonical", 0), ("cl", 0), ("deimos-min-threshold", 0),
                         ("rnd", 0)]
    assert {r.group for r in qp.QUEUE[:32]} == {qp.PAPER}
    assert {r.group for r in qp.QUEUE[32:]} == {qp.LATER}


def test_pending_skips_runs_with_done_json_only(qp: ModuleType, tmp_path: Path,
                                                finish: Finish) -> None:
    finish(tmp_path, "deimos-canonical/seed0", "rnd/seed0")
    (tmp_path / "cl" / "seed0").mkdir(parents=True)  # started, not finished
    todo = qp.pending(tmp_path)
    assert len(todo) == len(qp.QUEUE) - 2
    assert [(r.name, r.seed) for r in todo[:3]] == [
        ("cl", 0), ("deimos-min-threshold", 0), ("deimos-canonical", 1)]


def test_a_pair_of_one_seed_is_one_study_with_one_thread_each(qp: ModuleType) -> None:
    runs, lines = qp.next_unit(qp.QUEUE)
    assert runs == qp.QUEUE[:2]
    assert lines == ["paper deimos-canonical-cl-seed0 --task quad-arm --steps 13e6 --cells "
                     f"{qp.CELLS} --samplers deimos-canonical,cl --seeds 0 --workers 2"]


def test_one_run_goes_alone_when_a_pair_would_not_finish_before_the_end(qp: ModuleType) -> None:
    # 70 minutes left: under a pair's 95, over a single run's 65.
    runs, lines = qp.next_unit(qp.QUEUE, minutes_left=70)
    assert runs == qp.QUEUE[:1]
    assert lines == [f"paper deimos-canonical-seed0 {' '.join(qp.BASE_ARGS[qp.PAPER])} "
                     "--samplers deimos-canonical --seeds 0 --workers 1"]
    # Less than a single run's time: nothing finishes, so a pair starts for a kept machine.
    assert qp.next_unit(qp.QUEUE, minutes_left=20)[0] == qp.QUEUE[:2]
    assert qp.next_unit(qp.QUEUE, minutes_left=95)[0] == qp.QUEUE[:2]


def test_runs_of_different_seeds_and_methods_start_as_two_studies(qp: ModuleType) -> None:
    rnd2 = qp.Run(qp.PAPER, "rnd", 2)
    tau = qp.Run(qp.LATER, "deimos-tau0.1", 0, "deimos-tau0.1=deimos",
                 "deimos-tau0.1:threshold=0.1")
    runs, lines = qp.next_unit([rnd2, tau])
    assert runs == [rnd2, tau]
    assert lines == [
        f"paper rnd-seed2 {' '.join(qp.BASE_ARGS[qp.PAPER])} --samplers rnd --seeds 2 --workers 2",
        f"later deimos-tau0.1-seed0 {' '.join(qp.BASE_ARGS[qp.LATER])} --samplers "
        "deimos-tau0.1=deimos --seeds 0 --sampler-args deimos-tau0.1:threshold=0.1 --workers 2"]


def test_the_locking_group_pairs_only_within_one_grid(qp: ModuleType) -> None:
    tau1 = qp.Run(qp.LATER, "deimos-tau0.1", 1, "deimos-tau0.1=deimos",
                  "deimos-tau0.1:threshold=0.1")
    minmax0 = qp.Run(qp.LATER, "deimos-minmax-threshold", 0)
    minmax1 = qp.Run(qp.LATER, "deimos-minmax-threshold", 1)
    # tau seed 1 and minmax seed 0 are no grid of two, and two later-group studies would share
    # the directory's lock: the first one that is (minmax seed 1) is its partner.
    runs, lines = qp.next_unit([tau1, minmax0, minmax1])
    assert runs == [tau1, minmax1]
    assert lines[0].endswith("--samplers deimos-tau0.1=deimos,deimos-minmax-threshold --seeds 1 "
                             "--sampler-args deimos-tau0.1:threshold=0.1 --workers 2")
    # No partner at all: alone on both cores.
    assert qp.next_unit([tau1, minmax0]) == ([tau1], [qp._study([tau1], workers=1)])
    # The same method, two seeds: one grid.
    assert qp.next_unit([minmax0, minmax1])[1][0].endswith("--seeds 0,1 --workers 2")


def test_plan_of_a_session_is_pair_then_solo_then_a_pair_for_a_kept_machine(
        qp: ModuleType) -> None:
    # 170 minutes: a pair (0-95), then 75 left < 95, so a solo (95-160), then 10 left < 65.
    units = qp.plan(qp.QUEUE[:6], minutes_left=170)
    assert [(start, [(r.name, r.seed) for r in runs]) for start, runs in units] == [
        (0.0, [("deimos-canonical", 0), ("cl", 0)]),
        (95.0, [("deimos-min-threshold", 0)]),
        (160.0, [("rnd", 0), ("deimos-canonical", 1)]),
        (255.0, [("cl", 1)]),  # the last run has no partner
    ]
    assert [len(runs) for _, runs in qp.plan(qp.QUEUE, math.inf)].count(1) <= 1


def test_main_prints_the_next_unit_and_refuses_bad_input(
        qp: ModuleType, tmp_path: Path, capsys: pytest.CaptureFixture[str],
        monkeypatch: pytest.MonkeyPatch, finish: Finish) -> None:
    finish(tmp_path, *(f"{r.name}/seed{r.seed}" for r in qp.QUEUE[:-1]))
    monkeypatch.setattr(sys, "argv", ["queue_plan.py", str(tmp_path)])
    qp.main()
    assert capsys.readouterr().out.split()[:2] == ["later", "deimos-warm60-seed4"]
    monkeypatch.setattr(sys, "argv", ["queue_plan.py", str(tmp_path), "--plan"])
    qp.main()
    assert capsys.readouterr().out.splitlines()[-1] == "1 run(s) to go"
    finish(tmp_path, "deimos-warm60/seed4")
    monkeypatch.setattr(sys, "argv", ["queue_plan.py", str(tmp_path)])
    qp.main()
    assert capsys.readouterr().out == ""  # all finished: nothing to start
    for args, message in [([str(tmp_path / "nowhere")], "is not a directory"),
                          ([str(tmp_path), "--pair-minutes", "0"], "must be > 0"),
                          ([str(tmp_path), "--minutes-left", "nan"], "a number")]:
        monkeypatch.setattr(sys, "argv", ["queue_plan.py", *args])
        with pytest.raises(SystemExit):
            qp.main()
        assert message in capsys.readouterr().err


def test_pair_minutes_decide_whether_a_pair_fits_the_minutes_left(
        qp: ModuleType, tmp_path: Path, capsys: pytest.CaptureFixture[str],
        monkeypatch: pytest.MonkeyPatch) -> None:
    # 90 minutes left: under the default 95 per pair the head run goes alone on both cores;
    # at 80 per pair (queue.sh's QUEUE_PAIR_MINUTES) its partner of the same seed joins it.
    for extra, samplers, workers in [([], "deimos-canonical", "1"),
                                     (["--pair-minutes", "80"], "deimos-canonical,cl", "2")]:
        monkeypatch.setattr(sys, "argv", ["queue_plan.py", str(tmp_path), "--minutes-left", "90",
                                          *extra])
        qp.main()
        (line,) = capsys.readouterr().out.splitlines()
        words = line.split()
        assert words[words.index("--samplers") + 1] == samplers
        assert words[words.index("--workers") + 1] == workers


def _finished_run(run: Path, times: list[float], finished: float) -> None:
    run.mkdir(parents=True)
    (run / "progress.csv").write_text(
        "iteration,time\n" + "".join(f"{it},{t}\n" for it, t in enumerate(times)))
    (run / "done.json").write_text(json.dumps({"finished": finished, "iterations": len(times)}))


def test_a_resumed_run_counts_only_the_share_of_its_time_still_to_go(
        qp: ModuleType, tmp_path: Path) -> None:
    # Two finished runs of 4 iterations: iteration 1 had spent 20 of 100 s in one and 40 of 100 s
    # in the other (the later iterations evaluate, so they take longer); a third is damaged.
    _finished_run(tmp_path / "rnd" / "seed0", [1000, 1020, 1050, 1080], 1100)
    _finished_run(tmp_path / "rnd" / "seed1", [0, 40, 60, 90], 100)
    _finished_run(tmp_path / "cl" / "seed0", [5, 6], 5)  # finished when it started: left out
    _finished_run(tmp_path / "cl" / "seed1", [0, 90, 95], 100)  # another length: left out
    head, partner, fresh = qp.Run(qp.PAPER, "uniform", 0), qp.Run(qp.PAPER, "deimos", 0), \
        qp.Run(qp.PAPER, "uniform", 1)
    for run in (head, partner, fresh):  # 4 iterations: ceil(16 steps / (2 envs * 2 steps))
        run.directory(tmp_path).mkdir(parents=True)
        (run.directory(tmp_path) / "config.json").write_text(json.dumps(
            {"steps": 16, "num_envs": 2, "ppo": {"num_steps_per_env": 2}}))
    for run in (head, partner):
        (run.directory(tmp_path) / "checkpoints").mkdir(parents=True)
        (run.directory(tmp_path) / "checkpoints" / "model_1.pt").write_bytes(b"")
    (partner.directory(tmp_path) / "checkpoints" / "model_0.pt").write_bytes(b"")
    for odd in ("model_x.pt", "model_\u00b2.pt", "model_7.pt.tmp"):  # not a checkpoint's name
        (partner.directory(tmp_path) / "checkpoints" / odd).write_bytes(b"")
    shares = qp.left([head, partner, fresh], tmp_path)
    assert shares == pytest.approx({head: 0.7, partner: 0.7, fresh: 1.0})  # 1 - median(.2, .4)
    # 70 minutes left: a full pair (95) would not finish, this one (0.7 * 95 = 66.5) does.
    assert qp.next_unit([head, partner, fresh], 70, left=shares)[0] == [head, partner]
    assert qp.next_unit([head, partner, fresh], 70)[0] == [head]
    units = qp.plan([head, partner, fresh], math.inf, left=shares)
    assert [(start, len(runs)) for start, runs in units] == [(0.0, 2), (pytest.approx(66.5), 1)]
    # A checkpoint that no finished run reached (or no finished run at all) counts in full.
    (head.directory(tmp_path) / "checkpoints" / "model_9.pt").write_bytes(b"")
    assert qp.left([head], tmp_path)[head] == 1.0
    alone = tmp_path / "alone"
    (partner.directory(alone) / "checkpoints").mkdir(parents=True)
    (partner.directory(alone) / "checkpoints" / "model_1.pt").write_bytes(b"")
    assert qp.left([partner], alone)[partner] == 1.0
    # No config.json: its length is unknown, so it counts in full too.
    (partner.directory(tmp_path) / "config.json").unlink()
    assert qp.left([partner], tmp_path)[partner] == 1.0


def test_a_runs_length_is_what_its_config_trains_for(qp: ModuleType, tmp_path: Path) -> None:
    # The script keeps its own formula (queue.sh runs it with a python3 that may lack deimos):
    # it must agree with TrainConfig's, read back from a saved config.json.
    from deimos.train.config import saved_iterations

    config = {"steps": 20e6, "num_envs": 2048, "ppo": {"num_steps_per_env": 24}}
    (tmp_path / "config.json").write_text(json.dumps(config))
    assert qp._length(tmp_path) == saved_iterations(config) == 407
    (tmp_path / "config.json").write_text("{")
    assert qp._length(tmp_path) is None
