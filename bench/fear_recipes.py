"""Fear-network recipes replayed on a finished DEIMOS run's interactions, judged on held-out AUC.

Run:  python bench/fear_recipes.py RUN_DIR [--recipe NAME=K=V,... ...] [--quick]

A DEIMOS run's checkpoints (every 12 iterations) hold the sampler's FIFO of labelled
interactions, in order, and ``progress.csv`` says how many entered at each iteration
(``sampler/new_labelled``). With a FIFO of 2048 and 80-270 new interactions per iteration the
snapshots overlap, so they rebuild the run's stream of interactions, iteration by iteration
(where a 12-iteration window held more than the FIFO, its oldest part is lost and skipped).
Each recipe (hyper-parameters of the ``deimos`` sampler) is a fresh sampler fed that stream as
the run fed its own: observe one iteration's interactions, ``update()``. Its
``sampler/heldout_auc`` (the fear of the new interactions, scored before training on them) is
how well the recipe ranks data it has not seen. The same stream for every recipe: the choice of
a recipe rests on this ranking, never on evaluation crashes. The ``default`` recipe is the
run's own, and its replayed AUC is printed beside the logged one as a check of the replay.
"""

from __future__ import annotations

import argparse
import json
import statistics
from pathlib import Path

import torch

from deimos import GoalSpace, Interactions, make_sampler
from deimos.cli_types import parse_setting_pairs
from deimos.tasks.commands import task_goal_space
from deimos.train.checkpoints import list_checkpoints
from deimos.train.progress import progress_column

RECIPES = {
    "default": {},
    "epochs=1": {"epochs": 1},
    "buffer=8192": {"buffer_size": 8192},
    "epochs=1,buffer=8192": {"epochs": 1, "buffer_size": 8192},
    "lr=1e-3": {"learning_rate": 1e-3},
    "hidden=(32,32)": {"hidden_dims": (32, 32)},
}


def stream(run: Path) -> list[tuple[int, dict[str, torch.Tensor]]]:
    """``(iteration, labelled interactions that entered the FIFO at it)``, oldest first."""
    entered = {it: int(n) for it, n in
               progress_column(run / "progress.csv", "sampler/new_labelled").items()}
    out, last = [], -1
    for ckpt in list_checkpoints(run):
        state = torch.load(ckpt, map_location="cpu", weights_only=False)
        it, fifo = int(state["iter"]), state["infos"]["director"]["sampler"]["buffer"]
        iterations = [i for i in range(last + 1, it + 1) if entered.get(i, 0)]
        end = fifo["labels"].numel()
        chunks = []
        for i in reversed(iterations):  # newest first, from the FIFO's end
            n = entered[i]
            if n > end:
                break  # pushed out of the FIFO before this snapshot: lost
            chunks.append((i, {k: v[end - n:end] for k, v in fifo.items()}))
            end -= n
        out += reversed(chunks)
        last = it
    return out


def replay(chunks: list[tuple[int, dict[str, torch.Tensor]]], space: GoalSpace,
           state_dim: int, **recipe: object) -> dict[int, float]:
    """Held-out AUC per iteration of a fresh ``deimos`` sampler in ``space`` fed ``chunks``."""
    sampler = make_sampler("deimos", space, state_dim, seed=0, **recipe)
    aucs = {}
    for it, c in chunks:
        n = c["labels"].numel()
        sampler.observe(Interactions(
            states=c["states"], goals=c["goals"], next_goals=c["next_goals"],
            crashed=c["labels"] > 0.5, censored=torch.zeros(n, dtype=torch.bool),
            goal_reward=torch.zeros(n, space.n_groups)))
        stats = sampler.update()
        if "heldout_auc" in stats:
            aucs[it] = stats["heldout_auc"]
    return aucs


def logged(run: Path) -> dict[int, float]:
    """The run's own ``sampler/heldout_auc`` per iteration."""
    return progress_column(run / "progress.csv", "sampler/heldout_auc")


def summary(aucs: dict[int, float], last: int) -> str:
    """Mean held-out AUC over the second half and over the last 10 % of iterations."""
    def mean(lo: float) -> str:
        vals = [v for i, v in aucs.items() if i >= lo]
        return f"{statistics.fmean(vals):.3f} (n={len(vals)})" if vals else "-"
    return f"second half {mean(last / 2)}   last 10 % {mean(last * 0.9)}"


def main() -> None:
    """Rebuild the stream, replay every recipe, print the held-out AUCs."""
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("run", type=Path, help="a finished deimos run directory with checkpoints")
    ap.add_argument("--recipe", nargs="*", default=[], metavar="NAME=K=V,...",
                    help="extra recipes, e.g. wide=hidden_dims=(128,128)")
    ap.add_argument("--quick", action="store_true", help="the default recipe on 40 iterations")
    args = ap.parse_args()
    recipes = dict(RECIPES)
    for item in args.recipe:
        name, _, pairs = item.partition("=")
        recipes[name] = parse_setting_pairs([pairs], "recipe setting")
    try:
        chunks, own = stream(args.run), logged(args.run)
    except (OSError, ValueError) as exc:
        raise SystemExit(f"error: {exc}") from None
    if not chunks:
        raise SystemExit(f"error: {args.run} has no checkpoints with a fear sampler's FIFO")
    if args.quick:
        chunks, recipes = chunks[:40], {"default": {}}
    last = chunks[-1][0]
    state_dim = chunks[0][1]["states"].shape[1]
    space = task_goal_space(json.loads((args.run / "config.json").read_text())["task"])
    print(f"{args.run}: {sum(c['labels'].numel() for _, c in chunks)} interactions over "
          f"{len(chunks)} of {last + 1} iterations rebuilt from its checkpoints")
    print(f"  {'logged (the run)':<24} {summary(own, last)}")
    for name, recipe in recipes.items():
        print(f"  {name:<24} {summary(replay(chunks, space, state_dim, **recipe), last)}")


if __name__ == "__main__":
    main()
