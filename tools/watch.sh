#!/usr/bin/env bash
# Keeps a session's finished study runs safe: every 2 minutes, collects the runs that finished
# in $LAB_DIR/study-runs/quad-arm into results/v1/quad-arm, regenerates the report and commits results/
# only, naming each run and the commit it ran from (its config.json, "code"). Where README.md
# has no uncommitted edits, it also rewrites and commits README's generated Results block
# (`deimos report --readme`); otherwise it leaves README alone, so no hand edit is committed.
# Where the report fails, the collected runs are committed all the same.
#
#   LAB_DIR=DIR nohup bash tools/watch.sh > DIR/study-runs/watch.out 2>&1 &   # from the checkout
#   LAB_DIR=DIR WATCH_ONCE=1 bash tools/watch.sh                     # one pass, then stop
#
# It runs at normal priority: beside two study processes a `nice`d report takes ten times longer.
set -euo pipefail
cd "$(dirname "$0")/.."
if [[ -z "${LAB_DIR:-}" ]]; then
    echo "error: set LAB_DIR to the folder whose study-runs/quad-arm holds the runs," \
         "e.g. LAB_DIR=.. for the checkout's parent" >&2
    exit 1
fi
lab="$LAB_DIR"
[[ -d "$lab" ]] || { echo "error: LAB_DIR=$LAB_DIR is not a folder" >&2; exit 1; }
runs="$lab/study-runs/quad-arm"
command -v deimos > /dev/null || { echo "error: no deimos on PATH (activate the venv)" >&2; exit 1; }

say() { echo "$(date -u '+%F %T') $*"; }

once() {
    local out collected names readme=() report="report regenerated"
    out=$(deimos collect "$runs" --out results/v1/quad-arm 2>&1) || { say "collect failed: $out"; return; }
    collected=$(awk '/^collected/ {sub(":", "", $2); print $2}' <<< "$out")
    [[ -n "$collected" ]] || return 0
    names=$(while read -r run; do
        sha=$(python -c "import json, sys; print(json.load(open(sys.argv[1]))['code']['git_commit'][:7])" \
            "results/v1/quad-arm/$run/config.json")
        printf '%s (%s) ' "$run" "$sha"
    done <<< "$collected")
    # A report that fails (a block the runs cannot fill yet, a damaged file) must not keep the
    # collected runs from their commit, nor stop the watcher: it says so and commits them.
    if ! git diff --quiet -- README.md; then
        say "README.md has uncommitted edits: its Results block is left for you"
        deimos report results/v1/quad-arm ||
            { report="the report failed"; say "the report failed (above): committing the runs only"; }
    elif deimos report results/v1/quad-arm --readme README.md; then
        readme=(README.md)
    else
        report="the report or README's block failed"
        say "the report or README's block failed (above): committing the runs without the block"
    fi
    git add -- results/v1/quad-arm
    git commit -q -m "Study: ${names% } finished (collected by tools/watch.sh); $report" \
        -- results/v1/quad-arm "${readme[@]}"
    say "committed ${names% }"
}

while true; do
    once
    [[ -n "${WATCH_ONCE:-}" ]] && break
    sleep 120
done
