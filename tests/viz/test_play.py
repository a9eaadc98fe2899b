"""`deimos play`: an MP4 of the simulated states, its size, frame count and content."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from deimos.cli import main


def _play(checkpoint: Path, out: Path, *extra: str) -> subprocess.CompletedProcess[str]:
    """`deimos play` in a fresh process: MuJoCo picks its GL backend once, at import, and this
    test process imported it (without MUJOCO_GL) while collecting other tests."""
    env = {k: v for k, v in os.environ.items() if k != "MUJOCO_GL"}  # play's default: egl
    return subprocess.run([sys.executable, "-m", "deimos.cli", "play", "--checkpoint",
                           str(checkpoint), "--out", str(out), *extra],
                          capture_output=True, text=True, env=env, timeout=300)


def test_a_two_second_render_has_25_frames_per_second_of_the_given_size(
        tiny_run: Path, tmp_path: Path) -> None:
    ffmpeg = pytest.importorskip("imageio_ffmpeg")
    out, png = tmp_path / "v.mp4", tmp_path / "frame.png"
    done = _play(tiny_run / "checkpoints" / "model_5.pt", out, "--seconds", "2", "--width",
                 "96", "--height", "64", "--fps", "25", "--goal-period", "0.5", "--png",
                 str(png), "--sampler", "deimos")
    assert done.returncode == 0, done.stderr
    assert "50 frames at 96x64" in " ".join(done.stdout.split())  # rich wraps lines
    reader = ffmpeg.read_frames(str(out))
    meta = reader.__next__()
    assert meta["size"] == (96, 64) and meta["fps"] == 25
    frames = [np.frombuffer(f, np.uint8).reshape(64, 96, 3) for f in reader]
    assert len(frames) == 50  # 2 s x 25 frames/s, one every second 50 Hz control step
    # Not blank: a uniform image has no variance; a robot, terrain and caption make a lot.
    assert min(float(f.std()) for f in frames) > 10.0
    assert not (tmp_path / "v.tmp.mp4").exists()
    from PIL import Image
    assert Image.open(png).size == (96, 64)


def test_without_the_video_extra_play_fails_in_one_line_naming_it(
        tiny_run: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "imageio_ffmpeg", None)  # import imageio_ffmpeg fails
    with pytest.raises(SystemExit) as info:
        main(["play", "--checkpoint", str(tiny_run / "checkpoints" / "model_5.pt"), "--out",
              str(tmp_path / "v.mp4")])
    message = str(info.value)
    assert "\n" not in message and "pip install 'deimos-rl[video]'" in message
    assert not (tmp_path / "v.mp4").exists()


@pytest.mark.parametrize("args,named", [
    (["--sampler", "fearless"], "unknown --sampler 'fearless'"),
    (["--terrain", "moon"], "terrain='moon'"),
    (["--fps", "30"], "--fps 30"),
    (["--width", "95"], "--width 95"),
])
def test_bad_input_is_refused_in_one_line_naming_it(tiny_run: Path, tmp_path: Path,
                                                    args: list[str], named: str) -> None:
    pytest.importorskip("imageio_ffmpeg")
    with pytest.raises(SystemExit) as info:
        main(["play", "--checkpoint", str(tiny_run / "checkpoints" / "model_5.pt"), "--out",
              str(tmp_path / "v.mp4"), *args])
    assert named in str(info.value) and "\n" not in str(info.value)
    assert not list(tmp_path.iterdir())


def test_a_missing_checkpoint_is_named(tmp_path: Path) -> None:
    pytest.importorskip("imageio_ffmpeg")
    with pytest.raises(SystemExit, match=r"none\.pt does not exist"):
        main(["play", "--checkpoint", str(tmp_path / "none.pt")])
