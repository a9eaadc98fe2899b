"""``deimos fear-map``: what a checkpoint's fear network F(s_t, g_t, g') ranks as dangerous.

For a few states, F is drawn over a 2-D slice of next goals g' (by default vx × vy; the other
goal dims at the centre of the goal space: no yaw rate, the arm target at its box's centre).
On each map: the contour where the sampler's threshold cuts, and ``num_candidates`` uniform
candidates (over all goal dims, shown at their two plotted coordinates) filled where they pass
the threshold: DEIMOS picks one filled candidate at random (``deimos-canonical`` picks the
starred most feared one). The fear is the network's ranking of goals, not a calibrated crash
probability; each row shows the buffer AUC, the ROC AUC of the network on the FIFO of labelled
interactions saved with it (what ``sampler/buffer_auc`` in progress.csv reports).

The states come from a short rollout of the checkpoint's own deterministic policy on the
``medium`` preset (evaluation settings, uniform goals every 2 s, 18 envs: one per tile). Every
(observation, goal) pair after a step is a state s_t with its goal g_t as the director would
see them at a goal change. Four are picked by their observation and their env's tile type
(:func:`representative_states`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import torch
from torch import Tensor

from deimos.goals.metrics import roc_auc
from deimos.goals.samplers.registry import FEAR_SAMPLERS
from deimos.train.checkpoints import checkpoint_config
from deimos.viz.checkpoints import checkpoints_in, load_sampler_state, spread

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = ["CheckpointMaps", "FearMap", "FearMapConfig", "Probe", "buffer_auc",
           "checkpoint_maps", "draw_fear_maps", "fear_map", "representative_states",
           "write_fear_maps"]

_MIN_RISE = 0.03
"""Metres the ground must rise (or drop) ahead of the base for a stairs state; a medium-preset
riser is 12-16 cm."""


@dataclass(frozen=True)
class FearMapConfig:
    """What to map."""

    checkpoint: str
    """A checkpoint, or a run directory (its checkpoints, at most ``max_checkpoints`` evenly
    spread, one row each)."""
    out: str = "fear_map.png"
    dims: tuple[str, str] = ("vx", "vy")
    """The two goal dims of the slice (names in the goal space)."""
    resolution: int = 41
    """Grid points per axis."""
    max_checkpoints: int = 4
    terrain: str = "medium"
    """Terrain of the rollouts that provide the states."""
    rollout_seconds: float = 4.0
    num_envs: int = 18
    goal_period: float = 2.0
    seed: int = 0


@dataclass
class Probe:
    """A state s_t with its goal g_t, and what it is."""

    name: str
    state: Tensor | None
    """None where the rollout met no such state."""
    goal: Tensor | None
    note: str


@dataclass
class FearMap:
    """F over a grid of next goals for one probe (``fear[iy, ix]`` at ``(xs[ix], ys[iy])``)."""

    title: str
    xs: np.ndarray
    ys: np.ndarray
    fear: np.ndarray
    cut: np.ndarray | None
    """What the threshold is compared with over the grid (F, or F minus its minimum); None
    for a sampler without a threshold."""
    threshold: float | None
    candidates: np.ndarray
    """(N, 2) the plotted coordinates of uniform candidates over the whole goal space."""
    passing: np.ndarray
    """(N,) whether each candidate passes the threshold (for canonical: is the argmax)."""


@dataclass
class CheckpointMaps:
    """The maps of one checkpoint."""

    label: str
    auc: float | None
    warm: bool
    maps: list[FearMap | str]
    """A map per kind of state, or ``"<kind>: why"`` where the rollout did not meet it."""


def fear_map(sampler: Any, state: Tensor, goal: Tensor, dims: tuple[int, int] = (0, 1),
             resolution: int = 41, title: str = "", seed: int = 0) -> FearMap:
    """F(state, goal, g') over ``dims`` of g' (other dims at the space's centre).

    Also scores ``sampler.num_candidates`` uniform candidates over the whole space and marks
    which pass the sampler's rule.
    """
    space = sampler.space
    lo, hi = space.low, space.high
    xs = torch.linspace(float(lo[dims[0]]), float(hi[dims[0]]), resolution)
    ys = torch.linspace(float(lo[dims[1]]), float(hi[dims[1]]), resolution)
    gy, gx = torch.meshgrid(ys, xs, indexing="ij")
    grid = space.centre.expand(resolution * resolution, -1).clone()
    grid[:, dims[0]], grid[:, dims[1]] = gx.flatten(), gy.flatten()
    s, g = state.reshape(1, -1).float(), goal.reshape(1, -1).float()
    fear = sampler.scores(s, g, grid[None])[0].reshape(resolution, resolution)
    gen = torch.Generator().manual_seed(seed)
    cands = space.sample_uniform((1, getattr(sampler, "num_candidates", 128)), generator=gen)
    scores = sampler.scores(s, g, cands)[0]
    threshold = getattr(sampler, "threshold", None)
    if threshold is not None:  # the sampler's own rule (fear, or fear shifted / rescaled)
        cut = sampler._thresholded(fear.reshape(1, -1)).reshape(fear.shape)
        passing = sampler._thresholded(scores[None])[0] >= threshold
    else:  # deimos-canonical: the most feared candidate
        cut, passing = None, scores == scores.max()
    return FearMap(title, xs.numpy(), ys.numpy(), fear.numpy(),
                   None if cut is None else cut.numpy(), threshold,
                   cands[0][:, list(dims)].numpy(), passing.numpy())


def buffer_auc(sampler: Any) -> float | None:
    """ROC AUC of the fear on the sampler's FIFO (None without both crashes and survivals)."""
    buf = sampler.buffer
    n_crash = int(buf.labels.sum()) if len(buf) else 0
    if not 0 < n_crash < len(buf):
        return None
    return roc_auc(sampler.scores(buf.states, buf.goals, buf.next_goals[:, None])[:, 0],
                   buf.labels)


def representative_states(env: Any, policy: Any, seconds: float) -> list[Probe]:
    """Run ``policy`` for ``seconds`` and pick four states from what it met (in this order).

    After every step each env's observation and goal form a candidate s_t, g_t. With the
    ground heights ``h`` of its height scan (m, relative, in the base's heading frame):

    - *standing, flat ground*: a scan whose heights vary by less than 1 cm (std), with the
      smallest commanded plus actual planar speed;
    - *stairs up* / *stairs down*: on a stairs tile, the largest rise (at least +3 cm) / drop
      (at least 3 cm) of the mean ground from behind the base (x <= -0.3 m) to ahead of it
      (x >= 0.3 m);
    - *mid-gait, rough ground*: on a ``random_rough`` tile, at least 0.5 s into the episode,
      the fastest actual planar speed.

    A kind that the rollout never met (a policy that stays on the flat spawn platform never
    sees stairs) has ``state = None`` and a note saying so; the others' notes give the measured
    values.
    """
    cfg = env.cfg
    cols, start = {}, 0
    for block, width, _ in env.obs_layout:
        cols[block] = slice(start, start + width)
        start += width
    types = [env.terrain.types[t] for t in env.curriculum.types.tolist()]
    obs = env.get_observations()["policy"]
    states, goals, steps = [], [], []
    with torch.inference_mode():
        for _ in range(max(1, round(seconds / cfg.control_dt))):
            obs = env.step(policy(obs))[0]["policy"]
            states.append(obs.clone())
            goals.append(env.director.goals)
            steps.append(env.episode_length_buf.clone())
    s = torch.stack(states)  # (T, E, S)
    g = torch.stack(goals)
    age = torch.stack(steps).float() * cfg.control_dt
    nx, ny = len(cfg.height_scan_x), len(cfg.height_scan_y)
    h = -s[..., cols["height_scan"]].reshape(*s.shape[:2], nx, ny) / cfg.height_scale
    x = torch.tensor(cfg.height_scan_x)
    rise = h[..., x >= 0.3, :].mean(dim=(-1, -2)) - h[..., x <= -0.3, :].mean(dim=(-1, -2))
    flat = h.flatten(-2).std(dim=-1)
    speed = torch.linalg.norm(s[..., cols["base_lin_vel"]][..., :2], dim=-1) / cfg.lin_vel_scale
    wanted = torch.linalg.norm(g[..., :2], dim=-1) * cfg.lin_vel_range
    tile = np.array(types)

    def on(*kinds: str) -> Tensor:
        return torch.as_tensor(np.isin(tile, kinds)).expand_as(speed)

    def pick(name: str, score: Tensor, mask: Tensor) -> Probe:
        if not bool(mask.any()):
            return Probe(name, None, None,
                         f"none met in {seconds:g} s of rollout on {cfg.terrain} terrain")
        flat_idx = int(torch.where(mask, score, torch.tensor(-math.inf)).flatten().argmax())
        t, e = divmod(flat_idx, s.shape[1])
        note = (f"{types[e]} tile, {age[t, e]:.1f} s into the episode\nspeed {speed[t, e]:.2f} "
                f"m/s (goal {wanted[t, e]:.2f}), ground rise {rise[t, e]:+.2f} m")
        return Probe(name, s[t, e], g[t, e], note)

    stairs = on("stairs_up", "stairs_down")
    return [pick("standing, flat ground", -(speed + wanted), flat < 0.01),
            pick("stairs up", rise, stairs & (rise >= _MIN_RISE)),
            pick("stairs down", -rise, stairs & (rise <= -_MIN_RISE)),
            pick("mid-gait, rough ground", speed, on("random_rough") & (age >= 0.5))]


def checkpoint_maps(checkpoint: Path, cfg: FearMapConfig) -> CheckpointMaps:
    """Roll out a checkpoint's policy, pick the states, and map its fear network at each.

    Raises:
        ValueError: For a missing checkpoint or config.json, a run whose sampler has no fear
            network, or unknown goal dims; the message names it.

    """
    from deimos.goals.samplers.registry import make_sampler
    from deimos.tasks import evaluation_overrides, make_env, run_settings
    from deimos.train.checkpoints import load_policy

    config = checkpoint_config(checkpoint)
    if config["sampler"] not in FEAR_SAMPLERS:
        raise ValueError(f"{checkpoint} comes from a {config['sampler']!r} run: a fear map needs "
                         f"a fear network ({', '.join(FEAR_SAMPLERS)})")
    env = make_env(config["task"], cfg.num_envs, terrain=cfg.terrain,
                   goal_period=cfg.goal_period, seed=cfg.seed,
                   **{**run_settings(config), **evaluation_overrides()})
    names = env.goal_space.names
    unknown = [d for d in cfg.dims if d not in names]
    if unknown or len(set(cfg.dims)) != 2:
        raise ValueError(f"--dims {','.join(cfg.dims)}: need two different goal dims of "
                         f"{', '.join(names)}")
    iteration, state = load_sampler_state(checkpoint)
    sampler = make_sampler(config["sampler"], env.goal_space, env.num_obs,
                           **config.get("sampler_kwargs", {}))
    if state is not None:
        sampler.load_state_dict(state)
    dims = (names.index(cfg.dims[0]), names.index(cfg.dims[1]))
    probes = representative_states(env, load_policy(checkpoint), cfg.rollout_seconds)
    maps: list[FearMap | str] = [
        f"{p.name}: {p.note}" if p.state is None else
        fear_map(sampler, p.state, p.goal, dims, cfg.resolution, f"{p.name}\n{p.note}",
                 seed=cfg.seed) for p in probes]
    return CheckpointMaps(f"{checkpoint.name} (iteration {iteration})", buffer_auc(sampler),
                          bool(getattr(sampler, "choosing", sampler.warm)), maps)


def write_fear_maps(cfg: FearMapConfig) -> Path:
    """Map the checkpoint(s) of ``cfg`` and write the figure as a PNG; return its path."""
    from deimos.atomic import write_atomic

    ckpts = spread(checkpoints_in(Path(cfg.checkpoint)), cfg.max_checkpoints)
    if cfg.resolution < 2:
        raise ValueError(f"--resolution {cfg.resolution} (>= 2)")
    rows = [checkpoint_maps(c, cfg) for c in ckpts]
    config = checkpoint_config(ckpts[0])
    fig = draw_fear_maps(rows, cfg.dims, f"{config['task']} {config['sampler']} seed "
                                        f"{config['seed']}")
    out = Path(cfg.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    write_atomic(out, lambda p: fig.savefig(p, dpi=110, format="png"))
    import matplotlib.pyplot as plt

    plt.close(fig)
    return out


def draw_fear_maps(rows: list[CheckpointMaps], dims: tuple[str, str], title: str) -> Figure:
    """One row per checkpoint, one map per state, with the threshold cut and the candidates."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ncols = max(1, max(len(r.maps) for r in rows))
    fig, axes = plt.subplots(len(rows), ncols, figsize=(3.3 * ncols + 0.8, 3.3 * len(rows)),
                             squeeze=False, constrained_layout=True)
    for axrow, row in zip(axes, rows, strict=True):
        auc = "-" if row.auc is None else f"{row.auc:.2f}"
        warm = "" if row.warm else "\nnot warm (or in warm-up): goals still uniform"
        for k, ax in enumerate(axrow):
            m = row.maps[k] if k < len(row.maps) else ""
            if isinstance(m, str):
                ax.axis("off")
                ax.text(0.5, 0.5, f"{row.label}\n\n{m.replace(': ', ':' + chr(10))}",
                        ha="center", va="center", fontsize=8, transform=ax.transAxes)
                continue
            extent = (m.xs[0], m.xs[-1], m.ys[0], m.ys[-1])
            image = ax.imshow(m.fear, origin="lower", extent=extent, cmap="magma",
                              aspect="auto")
            bar = fig.colorbar(image, ax=ax, fraction=0.05, pad=0.02)
            bar.ax.tick_params(labelsize=6)
            if m.cut is not None and m.cut.min() < m.threshold <= m.cut.max():
                ax.contour(m.xs, m.ys, m.cut, levels=[m.threshold], colors="cyan",
                           linewidths=1.2)
            c, ok = m.candidates, m.passing
            ax.scatter(c[~ok, 0], c[~ok, 1], s=9, facecolors="none", edgecolors="0.75",
                       linewidths=0.6)
            ax.scatter(c[ok, 0], c[ok, 1], s=14 if m.threshold is not None else 80,
                       marker="o" if m.threshold is not None else "*", color="lime")
            ax.set_title(f"{row.label}, buffer AUC {auc}{warm}\n{m.title}", fontsize=7)
            ax.set_xlabel(f"next goal {dims[0]}", fontsize=8)
            ax.set_ylabel(f"next goal {dims[1]}", fontsize=8)
            ax.tick_params(labelsize=7)
    fig.suptitle(f"{title}. Colour: fear F(s, g, g') over next goals (other goal dims at the "
                 "centre), each map on its own scale: the network's ranking, not a calibrated "
                 "crash probability.\nCyan: where the threshold cuts. Dots: uniform candidates "
                 "over the whole goal space; green ones pass (DEIMOS picks one at random), "
                 "grey ones do not.", fontsize=8)
    return fig
