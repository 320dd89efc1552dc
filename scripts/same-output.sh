#!/usr/bin/env bash
# Runs the README's commands with two robcal builds and compares everything they print and
# write: standard output, standard error and exit code of each command, and every file the
# jobs and commands write (dates and journal timestamps masked, the capture folder named
# CAPTURE). Use it to check that a change of structure changed no result.
#
# Usage: scripts/same-output.sh BEFORE_BIN AFTER_BIN SCRATCH_DIR
#   BEFORE_BIN, AFTER_BIN  robcal binaries, each with its plugins beside it or in its deps/
#                          (a cargo target/<profile>/robcal, or an installation's bin/robcal)
#   SCRATCH_DIR            where the two captures go (SCRATCH_DIR/before, SCRATCH_DIR/after)
# Exit 0 when every captured file is identical, 1 otherwise (the differing files listed).
set -uo pipefail

if [ $# -ne 3 ]; then
    sed -n '2,12p' "$0" | sed 's/^# \{0,1\}//' >&2
    exit 2
fi
cd "$(dirname "$0")/.."

capture() {
    local bin=$1 d=$2
    rm -rf "$d" && mkdir -p "$d"
    local robot=configs/robots/irb2000.toml
    run() {
        local name=$1
        shift
        "$bin" "$@" >"$d/$name.out" 2>"$d/$name.err"
        echo $? >"$d/$name.rc"
    }
    run run-virtual run configs/jobs/irb2000-virtual.toml --force --output "$d/job-virtual" --quiet
    run run-paper run configs/jobs/irb2000-paper-fixed-orientation.toml --force --output "$d/job-paper" --quiet
    run run-compliance run configs/jobs/irb2000-virtual-compliance.toml --force --output "$d/job-compliance" --quiet
    run check-virtual check configs/jobs/irb2000-virtual.toml
    run check-paper check configs/jobs/irb2000-paper-fixed-orientation.toml
    run plan-virtual plan configs/jobs/irb2000-virtual.toml --output "$d/plan.csv"
    local m=$d/job-virtual/measurements.csv h=$d/job-virtual/held-out.csv cal=$d/job-virtual/calibrated.toml
    run identify identify --robot $robot --data "$m" --output "$d/id-cal.toml" --report "$d/id-report.json" --html "$d/id.html"
    run evaluate evaluate --robot "$cal" --data "$h"
    run evaluate-json evaluate --robot "$cal" --data "$h" --json --html "$d/eval.html"
    run predict predict --robot "$cal" --joints "$h" --output "$d/predict.csv"
    run analyze analyze --robot $robot --joints "$m"
    run analyze-json analyze --robot $robot --joints "$m" --json
    run controller-model controller-model --robot $robot --data "$m" --output "$d/cm.toml"
    # Targets: the first 20 held-out positions, tool pointing down.
    { echo "x,y,z,rx,ry,rz"; grep -v '^#' "$h" | awk -F, 'NR == 1 { for (i = 1; i <= NF; i++) c[$i] = i; next }
        NR <= 21 { print $c["x"] "," $c["y"] "," $c["z"] ",0,90,0" }'; } >"$d/targets.csv"
    run compensate-csv compensate --nominal $robot --calibrated "$cal" --targets "$d/targets.csv" --output "$d/compensated.csv" --iterate
    run compensate-csv-ctl compensate --nominal $robot --calibrated "$cal" --targets "$d/targets.csv" --output "$d/compensated-ctl.csv" --frame controller
    run compensate-rapid compensate --nominal $robot --calibrated "$cal" --program tests/data/programs/cell.mod --output "$d/cell-comp.mod" --iterate --report "$d/cell-report.json"
    run compensate-krl compensate --nominal $robot --calibrated "$cal" --program tests/data/programs/cell.dat --output "$d/cell-comp.dat" --frames tests/data/programs/config.dat --report "$d/cell-report.csv"
    run plugins plugins
    local bindir
    bindir=$(cd "$(dirname "$bin")" && pwd)
    find "$d" -type f -exec sed -i -E \
        -e "s#$d#CAPTURE#g" -e "s#$bindir#BINDIR#g" -e "s#$(dirname "$bindir")/lib#BINPARENT/lib#g" \
        -e 's#[0-9]{4}-[0-9]{2}-[0-9]{2}T[0-9]{2}:[0-9]{2}:[0-9]{2}(\.[0-9]+)?Z#DATE#g' \
        -e 's#"time":[0-9.e+-]+#"time":T#g' {} +
}

scratch=$(mkdir -p "$3" && cd "$3" && pwd)
capture "$1" "$scratch/before"
capture "$2" "$scratch/after"
if diff -rq "$scratch/before" "$scratch/after"; then
    echo "same output: $(find "$scratch/before" -type f | wc -l) files identical"
else
    exit 1
fi
