#!/usr/bin/env bash
# The quad-arm study's queue, from wherever it stands: sets up what is missing, then starts the
# remaining runs, two at a time, in the order and pairs that tools/queue_plan.py gives.
#
#   LAB_DIR=DIR STUDY_COMMIT_PAPER=C1 STUDY_COMMIT_LATER=C2 bash tools/queue.sh
#       # from the main checkout; logs to $LAB_DIR/study-runs/queue.log
#   QUEUE_STOP_AT="+160 min" bash tools/queue.sh   # the session ends then (`date -d` reads it)
#   QUEUE_DRY_RUN=1 bash tools/queue.sh   # set up, copy and cut back, but only print the plan
#   QUEUE_PAIR_MINUTES=80 QUEUE_STOP_AT=... bash tools/queue.sh   # nothing else will run beside
#
# With QUEUE_STOP_AT, a pair that could not finish before it gives way to one run alone on both
# cores, which can (tools/queue_plan.py). A pair counts 95 min, the slow end with development
# work or CI beside it; QUEUE_PAIR_MINUTES sets another figure (pairs alone took 74-77). Each
# method's runs come from one fixed commit, in its own worktree and venv in $LAB_DIR
# (study-wt-<commit>, venv-study-<commit>), each with constraints.txt's mujoco and rsl_rl, the
# committed runs': the paper's six from STUDY_COMMIT_PAPER, the later methods from
# STUDY_COMMIT_LATER (tools/README.md names results/v1's; there is no default). Finished runs
# are skipped, so the script is safe to rerun. Where $LAB_DIR/study-runs/quad-arm lacks them (a
# new machine), the committed finished runs are copied in first so that the studies skip them;
# runs that a stop cut off resume from their newest checkpoint, their logs cut back to it first
# (the paper's commit does not do that itself). Collecting finished runs into results/ is
# tools/watch.sh's.
set -euo pipefail
cd "$(dirname "$0")/.."
main="$PWD"
# The lab's folder: study-runs/ (the runs and logs), the worktrees and venvs of the study's
# commits. No default: a user's checkout has no such folder beside it.
if [[ -z "${LAB_DIR:-}" ]]; then
    echo "error: set LAB_DIR to the folder for study-runs/, the worktrees and the venvs," \
         "e.g. LAB_DIR=.. for the checkout's parent" >&2
    exit 1
fi
top="$LAB_DIR"
top="$(cd "$top" && pwd)" || { echo "error: LAB_DIR=$LAB_DIR is not a folder" >&2; exit 1; }
runs="$top/study-runs/quad-arm"
log="$top/study-runs/queue.log"
# The commits the two groups of tools/queue_plan.py run from: no default, since a user's study
# has its own and results/v1's are history (tools/README.md).
commit_of() {  # commit_of VARIABLE: the full hash it names, or an error naming it
    local name=$1 sha
    if [[ -z "${!name:-}" ]]; then
        echo "error: set $name to the commit the ${2} run from (tools/README.md names" \
             "results/v1's; each run's config.json records its own under code.git_commit)" >&2
        exit 1
    fi
    sha=$(git rev-parse --verify --quiet "${!name}^{commit}") ||
        { echo "error: $name=${!name} is not a commit of this repository" >&2; exit 1; }
    echo "$sha"
}
paper=$(commit_of STUDY_COMMIT_PAPER "paper's six methods")
later=$(commit_of STUDY_COMMIT_LATER "tau sweep and the later methods")
# The mujoco and rsl_rl of every committed run (config.json, "code"): others move a run's numbers.
constraints="$main/constraints.txt"

say() { echo "$(date -u '+%F %T') $*" | tee -a "$log"; }

tree_of() { echo "$top/study-wt-${1:0:7}"; }  # a commit's worktree and venv in the lab folder
venv_of() { echo "$top/venv-study-${1:0:7}"; }

setup() {  # setup COMMIT: its worktree and its venv, pinned
    local commit=$1 tree venv
    tree=$(tree_of "$commit") venv=$(venv_of "$commit")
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
        (cd "$tree" && "$venv/bin/python" -m pip install --quiet -c "$constraints" -e ".[tasks]")
    fi
    # A venv made before the pins (or by hand) may hold other versions: a no-op where it does not.
    "$venv/bin/python" -m pip install --quiet -c "$constraints" mujoco rsl-rl-lib
}

study() {  # study WORKTREE VENV LOGNAME ARGS...
    local tree=$1 venv=$2 name=$3
    shift 3
    say "study ($name): $*"
    (cd "$tree" && "$venv/bin/deimos" study "$@" --out "$runs") \
        >> "$top/study-runs/$name.log" 2>&1 || say "study ($name) exited with $?"
}

mkdir -p "$runs"
if [[ -n "${QUEUE_PAIR_MINUTES:-}" && ! "$QUEUE_PAIR_MINUTES" =~ ^[0-9]+([.][0-9]+)?$ ]]; then
    echo "error: QUEUE_PAIR_MINUTES=$QUEUE_PAIR_MINUTES is not a number of minutes" >&2
    exit 1
fi
if [[ -n "${QUEUE_STOP_AT:-}" ]]; then  # read once: "+160 min" means from now, not from each unit
    stop=$(date -d "$QUEUE_STOP_AT" +%s) ||
        { echo "error: QUEUE_STOP_AT=$QUEUE_STOP_AT is not a time that date -d reads" >&2; exit 1; }
    say "the session ends at $(date -u -d "@$stop" '+%F %T') UTC"
fi
# Never under a running study: the cut-back below would drop a live run's rows. The paper's
# commit's studies take no lock, so look for the process too.
if pgrep -f "deimos study .*--out $runs" > /dev/null ||
        ! flock --nonblock "$runs/.lock" true 2> /dev/null; then
    echo "error: a study is running in $runs; wait for it or stop it first" >&2
    exit 1
fi
setup "$paper"
setup "$later"
for done in results/v1/quad-arm/*/seed*/done.json; do
    run="${done%/done.json}"
    target="$runs/${run#results/v1/quad-arm/}"
    if [[ ! -e "$target/done.json" ]]; then
        rm -rf "$target" && mkdir -p "$(dirname "$target")" && cp -r "$run" "$target"
        say "copied the finished run $run into $runs"
    fi
done
"$(venv_of "$later")/bin/python" - "$runs" <<'EOF'
import sys
from pathlib import Path

from deimos.rundir import checkpoint_iteration, latest_checkpoint, truncate_logs

for run in sorted(Path(sys.argv[1]).glob("*/seed*")):
    ckpt = latest_checkpoint(run)
    if not (run / "done.json").exists() and ckpt is not None:
        print(f"{run}: cut back to {ckpt.name}")
        truncate_logs(run, checkpoint_iteration(ckpt))
EOF

# The queue's runs and the choice of what to start next live in tools/queue_plan.py. Each of
# its lines is one `deimos study` process: "<group> <log name> <arguments>".
plan() {
    python3 tools/queue_plan.py "$runs" "$@" \
        ${stop:+--minutes-left $(( (stop - $(date +%s)) / 60 ))} \
        ${QUEUE_PAIR_MINUTES:+--pair-minutes "$QUEUE_PAIR_MINUTES"}
}
if [[ -n "${QUEUE_DRY_RUN:-}" ]]; then
    plan --plan | tee -a "$log"
    exit 0
fi
while :; do
    next=$(plan)
    [[ -n "$next" ]] || break
    mapfile -t unit <<< "$next"
    before=$(plan --plan | tail -n 1)
    for line in "${unit[@]}"; do
        read -r group name args <<< "$line"
        case $group in
            paper) commit=$paper ;;
            later) commit=$later ;;
            *) echo "error: the plan names an unknown group: $line" >&2; exit 1 ;;
        esac
        # shellcheck disable=SC2086  # the plan's arguments hold no spaces
        study "$(tree_of "$commit")" "$(venv_of "$commit")" "$name" $args &
    done
    wait
    if [[ "$(plan --plan | tail -n 1)" == "$before" ]]; then
        say "the last unit finished no run (see its logs in $top/study-runs); stopping"
        exit 1
    fi
done
say "queue done"
