"""examples/gymnasium_goal_reaching.py at a tiny budget: both samplers, finite, deterministic."""

from __future__ import annotations

import importlib.util
import json
import math
import subprocess
import sys
from pathlib import Path

import pytest

try:
    import gymnasium  # noqa: F401
except ImportError:
    pytest.skip('needs gymnasium: pip install "deimos-rl[gymnasium]"', allow_module_level=True)

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "gymnasium_goal_reaching.py"
TINY = ["--steps", "4096", "--num-envs", "8", "--eval-steps", "256", "--goal-period", "4",
        "--seed", "3", "--log-every", "1"]
KEYS = {"train_crashes", "train_env_steps", "eval_crashes", "eval_env_steps",
        "eval_crashes_per_1k_steps", "eval_goal_reward"}


def load_example():
    spec = importlib.util.spec_from_file_location("gymnasium_goal_reaching", EXAMPLE)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # its dataclass looks its module up
    spec.loader.exec_module(module)
    return module


def table(stdout: str) -> list[str]:
    """The results table: the lines after the 'results (' header."""
    lines = stdout.splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith("results ("))
    return lines[start:]


def test_the_example_reports_both_samplers_finitely_and_deterministically(tmp_path, capsys):
    out = tmp_path / "results.json"
    proc = subprocess.run([sys.executable, str(EXAMPLE), *TINY, "--json", str(out)],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    saved = json.loads(out.read_text())
    results = saved["results"]
    assert list(results) == ["uniform", "deimos"]
    for name, r in results.items():
        assert set(r) == KEYS, name
        assert all(math.isfinite(v) for v in r.values()), (name, r)
        assert r["train_env_steps"] == 4096 and r["eval_env_steps"] == 256
        assert r["train_crashes"] == int(r["train_crashes"]) >= 0
        assert r["eval_crashes_per_1k_steps"] == pytest.approx(1000 * r["eval_crashes"] / 256)
        assert 0.0 <= r["eval_goal_reward"] <= 1.0
    rows = table(proc.stdout)
    assert rows[1].split()[:2] == ["sampler", "train"]
    for row, (name, r) in zip(rows[2:], results.items(), strict=True):
        cells = row.split()
        assert cells[0] == name and int(cells[1]) == r["train_crashes"]
        assert int(cells[2]) == r["eval_crashes"] and float(cells[4]) == round(
            r["eval_goal_reward"], 4)
    # the director ran: per-iteration logs, with the fear network's AUC for deimos only
    assert "uniform iteration 8/8" in proc.stdout and "deimos iteration 8/8" in proc.stdout
    assert "fear AUC" in proc.stdout.split("deimos iteration 1/8")[1]
    assert "fear AUC" not in proc.stdout.split("deimos iteration 1/8")[0]

    # the same seed in this process gives the same numbers, bit for bit
    again = load_example().main(TINY)
    assert again == results
    assert table(capsys.readouterr().out) == rows


def test_the_example_refuses_unknown_samplers(capsys):
    with pytest.raises(SystemExit) as info:
        load_example().main(["--samplers", "uniform,fearless"])
    assert info.value.code == 2
    assert "unknown ['fearless']" in capsys.readouterr().err
