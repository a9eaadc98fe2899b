#!/usr/bin/env bash
# Keeps a session's finished study runs safe: every 2 minutes, collects the runs that finished
# in RUNS (the study's --out folder) into RESULTS (a results folder of this checkout),
# regenerates RESULTS's report and commits RESULTS only, naming each run and the commit it ran
# from (its config.json, "code"). Where README.md's generated Results block is RESULTS's (the
# command in its first line names it) and README has no uncommitted edits, it also regenerates
# the block with that command (its --beside included) and commits it; otherwise it leaves
# README alone, so that no hand edit and no other study's block is touched. Where the report
# fails, the collected runs are committed all the same.
#
#   nohup bash tools/watch.sh RUNS RESULTS > watch.out 2>&1 &   # from the checkout
#   WATCH_ONCE=1 bash tools/watch.sh RUNS RESULTS               # one pass, then stop
#
# e.g. RUNS=DIR/quad-arm RESULTS=results/v2/quad-arm. It runs at normal priority: beside two
# study processes a `nice`d report takes ten times longer.
set -euo pipefail
if [[ $# -ne 2 ]]; then
    echo "usage: bash tools/watch.sh RUNS RESULTS: the study's --out folder and the results" \
         "folder of this checkout to collect it into, e.g. DIR/quad-arm results/v2/quad-arm" >&2
    exit 1
fi
runs="$(cd "$1" 2> /dev/null && pwd)" || { echo "error: RUNS=$1 is not a folder" >&2; exit 1; }
cd "$(dirname "$0")/.."
results="$2"
[[ "$results" != /* && "$results" != ..* ]] ||
    { echo "error: RESULTS=$results must be a folder inside this checkout" >&2; exit 1; }
command -v deimos > /dev/null || { echo "error: no deimos on PATH (activate the venv)" >&2; exit 1; }

say() { echo "$(date -u '+%F %T') $*"; }

# The README block's own command where its study is RESULTS; nothing otherwise.
block_command() {
    python -c 'import sys; from deimos.study.report.readme import block_command as c
print(c("README.md", sys.argv[1]) or "")' "$results"
}

once() {
    local out collected names readme=() report="report regenerated" cmd
    out=$(deimos collect "$runs" --out "$results" 2>&1) || { say "collect failed: $out"; return; }
    collected=$(awk '/^collected/ {sub(":", "", $2); print $2}' <<< "$out")
    [[ -n "$collected" ]] || return 0
    names=$(while read -r run; do
        sha=$(python -c "import json, sys; print(json.load(open(sys.argv[1]))['code']['git_commit'][:7])" \
            "$results/$run/config.json")
        printf '%s (%s) ' "$run" "$sha"
    done <<< "$collected")
    cmd=$(block_command)
    # A report that fails (a damaged file) must not keep the collected runs from their commit,
    # nor stop the watcher: it says so and commits them.
    if [[ -z "$cmd" ]] || ! git diff --quiet -- README.md; then
        if [[ -z "$cmd" ]]; then
            say "README.md's Results block is not $results's: it is left alone"
        else
            say "README.md has uncommitted edits: its Results block is left for you"
        fi
        deimos report "$results" ||
            { report="the report failed"; say "the report failed (above): committing the runs only"; }
    # shellcheck disable=SC2086  # the block's command, split into its words
    elif deimos ${cmd#deimos }; then
        readme=(README.md)
    else
        report="the report or README's block failed"
        say "the report or README's block failed (above): committing the runs without the block"
    fi
    git add -- "$results"
    git commit -q -m "Study: ${names% } finished (collected by tools/watch.sh); $report" \
        -- "$results" "${readme[@]}"
    say "committed ${names% }"
}

while true; do
    once
    [[ -n "${WATCH_ONCE:-}" ]] && break
    sleep 120
done
