"""Checkpoints written before the refactor (by the study's commit, 813c5b8) load and resume.

The fixture ``fixtures/checkpoint_813c5b8`` was written by that commit with
``fixtures/make_old_checkpoint.py``. Today's code must read its policy, restore its director,
and continue the run; and, since the refactor moved no number, the same config run today must
write the same networks.
"""

from __future__ import annotations

import csv
import dataclasses
import importlib.util
import json
import shutil
from pathlib import Path

import pytest
import torch

from deimos.train import train
from deimos.train.checkpoints import latest_checkpoint, load_policy

FIXTURES = Path(__file__).parent / "fixtures"
OLD_RUN = FIXTURES / "checkpoint_813c5b8"


def _make_old():
    spec = importlib.util.spec_from_file_location("make_old_checkpoint",
                                                  FIXTURES / "make_old_checkpoint.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _rows(path: Path) -> list[dict[str, str]]:
    with path.open(newline="") as f:
        return list(csv.DictReader(f))


def test_fixture_comes_from_the_study_commit() -> None:
    code = json.loads((OLD_RUN / "config.json").read_text())["code"]
    assert code["git_commit"].startswith("813c5b8") and not code["git_dirty"]


@pytest.mark.usefixtures("fixture_versions")
def test_old_checkpoint_equals_the_same_run_made_today(tmp_path: Path) -> None:
    out = train(_make_old().old_config(str(tmp_path / "today")))
    old = torch.load(latest_checkpoint(OLD_RUN), map_location="cpu", weights_only=False)
    new = torch.load(latest_checkpoint(out), map_location="cpu", weights_only=False)
    assert latest_checkpoint(out).name == latest_checkpoint(OLD_RUN).name
    for key in ("actor_state_dict", "critic_state_dict"):
        assert old[key].keys() == new[key].keys()
        for name, tensor in old[key].items():
            assert torch.equal(tensor, new[key][name]), f"{key}.{name}"
    obs = torch.randn(4, old["actor_state_dict"]["mlp.0.weight"].shape[1],
                      generator=torch.Generator().manual_seed(0))
    assert torch.equal(load_policy(latest_checkpoint(OLD_RUN))(obs),
                       load_policy(latest_checkpoint(out))(obs))


def test_old_run_resumes_with_todays_code(tmp_path: Path) -> None:
    run = tmp_path / "old"
    shutil.copytree(OLD_RUN, run)
    cfg = dataclasses.replace(_make_old().old_config(str(run)), resume=True,
                              steps=16 * 24 * 5)
    train(cfg)
    old_rows, rows = _rows(OLD_RUN / "progress.csv"), _rows(run / "progress.csv")
    assert [r["iteration"] for r in rows] == ["0", "1", "2", "3", "4"]
    assert rows[:3] == old_rows   # the old iterations are kept as they were
    assert latest_checkpoint(run).name == "model_4.pt"
    # The director continues: its FIFO holds at least the checkpoint's interactions, and the
    # fear network is warm from the first resumed iteration (a fresh director would start empty
    # and cold).
    saved = torch.load(latest_checkpoint(OLD_RUN), map_location="cpu", weights_only=False)
    fifo = saved["infos"]["director"]["sampler"]["buffer"]["labels"].numel()
    assert fifo > 16
    assert float(rows[3]["sampler/buffer"]) >= fifo
    assert float(rows[3]["sampler/warm"]) == 1.0


def test_a_checkpoint_missing_its_director_names_what_is_missing(tmp_path: Path) -> None:
    run = tmp_path / "old"
    shutil.copytree(OLD_RUN, run)
    path = latest_checkpoint(run)
    saved = torch.load(path, map_location="cpu", weights_only=False)
    saved["infos"] = {}
    torch.save(saved, path)
    cfg = dataclasses.replace(_make_old().old_config(str(run)), resume=True,
                              steps=16 * 24 * 5)
    with pytest.raises(ValueError, match="cannot be resumed: it has no director"):
        train(cfg)


@pytest.mark.parametrize(("fmt", "message"), [(99, "99, newer than this deimos-rl"),
                                             (0, "0, not a format number"),
                                             (True, "True, not a format number")])
def test_a_checkpoint_of_another_format_names_its_format(tmp_path: Path, fmt: object,
                                                         message: str) -> None:
    run = tmp_path / "old"
    shutil.copytree(OLD_RUN, run)
    path = latest_checkpoint(run)
    saved = torch.load(path, map_location="cpu", weights_only=False)
    saved["infos"]["checkpoint_format"] = fmt
    torch.save(saved, path)
    cfg = dataclasses.replace(_make_old().old_config(str(run)), resume=True,
                              steps=16 * 24 * 5)
    with pytest.raises(ValueError, match=f"checkpoint_format is {message}"):
        train(cfg)


def test_the_fixture_is_task_v1_and_says_so() -> None:
    # The fixture's commit predates task versions: its config.json has no task_version, which
    # means v1, and its maker asks for v1 explicitly today.
    saved = json.loads((OLD_RUN / "config.json").read_text())
    assert "task_version" not in saved
    assert _make_old().old_config("x").task_version == "v1"


def test_todays_task_refuses_a_v1_checkpoint_naming_both_versions(tmp_path: Path) -> None:
    run = tmp_path / "old"
    shutil.copytree(OLD_RUN, run)
    cfg = dataclasses.replace(_make_old().old_config(str(run)), resume=True,
                              steps=16 * 24 * 5, task_version="v2")
    with pytest.raises(ValueError, match=r"task_version: 'v1' in config.json, 'v2' now"):
        train(cfg)
    with pytest.raises(ValueError, match="the checkpoint is of task v1, this env is task v2"):
        train(dataclasses.replace(cfg, override=True))
