#!/usr/bin/env bash
# Issue 21's CI acceptance: run `CI=true bash .ci/run` on fresh clones of this checkout's HEAD,
# RUNS times in a row, while another CPU-heavy process (a busy loop per core given) and
# another ROS 2 pipeline (`lbcs demo` in a loop, on its own free domain) run beside it.
#   bash scripts/ci_under_load.sh [RUNS=3] [HOGS=1]
# Prints one line per run (exit status, wall seconds) and exits non-zero if any run failed.
# The clones go to a temporary folder; ../shared is linked beside them when it exists, as in
# a developer's checkout. CI_LOAD_LOGS=DIR keeps each run's full log there (ciN.log).
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
runs=${1:-3} hogs=${2:-1}
repo=$PWD head=$(git rev-parse HEAD)
work=$(mktemp -d)
pids=()
cleanup() {
    for pid in "${pids[@]}"; do kill -- "-$pid" 2>/dev/null || kill "$pid" 2>/dev/null || true; done
    rm -rf "$work"
}
trap cleanup EXIT
[[ -d ../shared ]] && ln -s "$(cd ../shared && pwd)" "$work/shared"

# The other ROS 2 pipeline runs from this checkout's Jazzy venv (set up if missing).
venv=$(scripts/setup_env.sh jazzy | tail -n 1)
set -m
for _ in $(seq "$hogs"); do
    python3 -c 'while True: pass' & pids+=($!)
done
(
    # shellcheck source=/dev/null
    source "$venv/bin/activate" && source scripts/ros_env.sh >/dev/null
    while true; do lbcs demo --logs "$work/demo-logs" >/dev/null 2>&1 || true; rm -rf "$work/demo-logs"; done
) & pids+=($!)
set +m

status=0
for i in $(seq "$runs"); do
    clone="$work/ci$i"
    git clone -q "$repo" "$clone" && git -C "$clone" checkout -q "$head"
    start=$SECONDS
    rc=0
    (cd "$clone" && CI=true bash .ci/run >"$work/ci$i.log" 2>&1) || rc=$?
    echo "run $i: exit $rc in $((SECONDS - start)) s (load $(cut -d' ' -f1-3 /proc/loadavg))"
    tail -n 3 "$work/ci$i.log" | sed 's/^/    /'
    [[ -z ${CI_LOAD_LOGS:-} ]] || { mkdir -p "$CI_LOAD_LOGS" && cp "$work/ci$i.log" "$CI_LOAD_LOGS/"; }
    ((rc == 0)) || { status=1; grep -E "FAILED|Error" "$work/ci$i.log" | head -n 20 | sed 's/^/    /'; }
    rm -rf "$clone"
done
exit "$status"
