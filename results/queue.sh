#!/usr/bin/env bash
# The quad-arm study's queue, from wherever it stands: sets up what is missing, then runs each
# remaining study in order, one at a time (a study holds its directory's lock).
#
#   bash results/queue.sh            # from the main checkout; logs to ../study-runs/queue.log
#   QUEUE_DRY_RUN=1 bash results/queue.sh   # set up, copy and cut back, but only name the studies
#
# Each method's runs come from one fixed commit, in its own worktree and venv beside this
# checkout: the paper's six from 813c5b8 (../study-wt, ../venv-study), the later methods from
# d3f0293 (../study-wt2, ../venv-study2). Finished runs are skipped, so the script is safe to
# rerun. Where ../study-runs/quad-arm is missing (a new machine), the committed finished runs are
# copied in first so that the studies skip them; runs that a stop cut off resume from their
# newest checkpoint, their logs cut back to it first (813c5b8 does not do that itself).
# Collecting finished runs into results/ is separate (results/README.md, "After each run").
set -euo pipefail
cd "$(dirname "$0")/.."
main="$PWD"
top="$(dirname "$main")"
runs="$top/study-runs/quad-arm"
log="$top/study-runs/queue.log"
cells="medium:0.5,medium:2,medium:10,easy:2,hard:2"

say() { echo "$(date -u '+%F %T') $*" | tee -a "$log"; }

setup() {  # setup COMMIT WORKTREE VENV
    local commit=$1 tree=$2 venv=$3
    if [[ ! -d "$tree" ]]; then
        git worktree prune
        git worktree add --detach "$tree" "$commit"
    fi
    [[ "$(git -C "$tree" rev-parse HEAD)" == "$(git rev-parse "$commit")" ]] ||
        { echo "error: $tree is not at $commit" >&2; exit 1; }
    if [[ ! -x "$venv/bin/deimos" ]]; then
        python3 -m venv "$venv"
        "$venv/bin/python" -m pip install --quiet --upgrade pip
        "$venv/bin/python" -m pip install --quiet "torch==2.13.0"
        (cd "$tree" && "$venv/bin/python" -m pip install --quiet -e ".[tasks]")
    fi
}

study() {  # study WORKTREE VENV LOGNAME ARGS...
    local tree=$1 venv=$2 name=$3
    shift 3
    say "study ($name): $*"
    if [[ -n "${QUEUE_DRY_RUN:-}" ]]; then return; fi
    (cd "$tree" && "$venv/bin/deimos" study "$@" --workers 2 --out "$runs") \
        >> "$top/study-runs/$name.log" 2>&1 || say "study ($name) exited with $?"
}

mkdir -p "$runs"
# Never under a running study: the cut-back below would drop a live run's rows. 813c5b8's
# studies take no lock, so look for the process too.
if pgrep -f "deimos study .*--out $runs" > /dev/null ||
        ! flock --nonblock "$runs/.lock" true 2> /dev/null; then
    echo "error: a study is running in $runs; wait for it or stop it first" >&2
    exit 1
fi
setup 813c5b8 "$top/study-wt" "$top/venv-study"
setup d3f0293 "$top/study-wt2" "$top/venv-study2"
for done in results/quad-arm/*/seed*/done.json; do
    run="${done%/done.json}"
    target="$runs/${run#results/quad-arm/}"
    if [[ ! -e "$target/done.json" ]]; then
        rm -rf "$target" && mkdir -p "$(dirname "$target")" && cp -r "$run" "$target"
        say "copied the finished run $run into $runs"
    fi
done
"$top/venv-study2/bin/python" - "$runs" <<'EOF'
import sys
from pathlib import Path

from deimos.rundir import latest_checkpoint, truncate_logs

for run in sorted(Path(sys.argv[1]).glob("*/seed*")):
    ckpt = latest_checkpoint(run)
    if not (run / "done.json").exists() and ckpt is not None:
        print(f"{run}: cut back to {ckpt.name}")
        truncate_logs(run, int(ckpt.stem.removeprefix("model_")))
EOF

old=("$top/study-wt" "$top/venv-study")
new=("$top/study-wt2" "$top/venv-study2")
# 813c5b8's CLI: --task, --steps, --cells. The paper's six: 3 seeds each, then uniform and
# deimos to 10 seeds.
study "${old[@]}" study2 --task quad-arm --steps 13e6 --cells "$cells" \
    --samplers deimos-canonical,cl,deimos-min-threshold,rnd --seeds 0-2
study "${old[@]}" study3 --task quad-arm --steps 13e6 --cells "$cells" \
    --samplers uniform,deimos --seeds 0-9
# d3f0293's CLI: --train.*. The tau sweep, then the extra methods.
later=(--train.task quad-arm --train.steps 13e6 --train.eval.cells "$cells")
study "${new[@]}" study4 "${later[@]}" --samplers deimos-tau0.1=deimos,deimos-tau0.3=deimos \
    --sampler-args deimos-tau0.1:threshold=0.1 deimos-tau0.3:threshold=0.3 --seeds 0-2
study "${new[@]}" study5 "${later[@]}" --samplers deimos-minmax-threshold --seeds 0-4
study "${new[@]}" study6 "${later[@]}" --samplers deimos-warm60=deimos \
    --sampler-args deimos-warm60:warmup_updates=60 --seeds 0-4
say "queue done"
