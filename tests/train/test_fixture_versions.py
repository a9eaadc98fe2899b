"""The bit-for-bit tests' guard: other versions than the fixtures' skip them, or fail them in CI."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from deimos import provenance

RECORDED = json.loads((Path(__file__).parent / "fixtures" / "checkpoint_813c5b8"
                       / "config.json").read_text())["code"]


def _installed(monkeypatch: pytest.MonkeyPatch, **versions: str) -> None:
    monkeypatch.setattr(provenance, "code_version", lambda: {**RECORDED, **versions})


def test_the_fixtures_versions_pass_and_a_local_label_does_not_count(
        monkeypatch: pytest.MonkeyPatch, request: pytest.FixtureRequest) -> None:
    assert RECORDED["torch"] == "2.13.0+cpu" and RECORDED["mujoco"] == "4.1.0"
    _installed(monkeypatch, torch="2.13.0")  # PyPI's name for the same CPU build
    monkeypatch.setenv("DEIMOS_REQUIRE_FIXTURE_VERSIONS", "1")
    request.getfixturevalue("fixture_versions")  # neither skips nor fails


def test_another_mujoco_skips_naming_both_versions_or_fails_where_required(
        monkeypatch: pytest.MonkeyPatch, request: pytest.FixtureRequest) -> None:
    _installed(monkeypatch, mujoco="4.2.0")
    monkeypatch.delenv("DEIMOS_REQUIRE_FIXTURE_VERSIONS", raising=False)
    with pytest.raises(pytest.skip.Exception, match=r"mujoco 4\.1\.0 \(installed: 4\.2\.0\)"):
        request.getfixturevalue("fixture_versions")


def test_ci_fails_instead_of_skipping(monkeypatch: pytest.MonkeyPatch,
                                      request: pytest.FixtureRequest) -> None:
    _installed(monkeypatch, rsl_rl="5.6.0")
    monkeypatch.setenv("DEIMOS_REQUIRE_FIXTURE_VERSIONS", "1")
    with pytest.raises(pytest.fail.Exception, match=r"rsl_rl 5\.5\.2 \(installed: 5\.6\.0\)"):
        request.getfixturevalue("fixture_versions")
