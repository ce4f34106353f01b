#!/usr/bin/env bash
# Bench the simulator of two commits in one run on the same machine, pinned to one core,
# alternating A (BASE_REV) and B (REV, default: this working tree), in ABBA order, so that
# a busy spell slows both alike; prints each run's agent-steps/s and the medians.
#
#   scripts/bench_sim_compare.sh BASE_REV [REV]
#
# Environment: ROUNDS (5), SECONDS_PER_RUN (3), AGENTS (80), WORLDS (1), SCENARIO (basic),
# CORE (0), PYTHON (.venv/bin/python). Each tree runs its own code: the same interpreter
# with PYTHONPATH at that tree's server/ and SWARMNAV_SCENARIOS at its scenarios/ (checked:
# the script prints where swarmnav_server was imported from). Numba compiles each tree's
# kernels once, into that tree's __pycache__, before the timed runs.
set -euo pipefail

if [[ $# -lt 1 || $# -gt 2 ]]; then
    echo "usage: $0 BASE_REV [REV]" >&2
    exit 2
fi
root=$(git rev-parse --show-toplevel)
python=${PYTHON:-$root/.venv/bin/python}
rounds=${ROUNDS:-5}
seconds=${SECONDS_PER_RUN:-3}
agents=${AGENTS:-80}
worlds=${WORLDS:-1}
scenario=${SCENARIO:-basic}
core=${CORE:-0}

tmp=$(mktemp -d)
trees=()
cleanup() {
    for tree in "${trees[@]}"; do git -C "$root" worktree remove --force "$tree" >/dev/null 2>&1 || true; done
    rm -rf "$tmp"
}
trap cleanup EXIT

checkout() {  # checkout REV DIR: a detached worktree of REV at DIR
    git -C "$root" worktree add --quiet --detach "$2" "$1"
    trees+=("$2")
}
checkout "$1" "$tmp/a"
tree_a=$tmp/a
label_a=$(git -C "$root" rev-parse --short "$1")
if [[ $# -eq 2 ]]; then
    checkout "$2" "$tmp/b"
    tree_b=$tmp/b
    label_b=$(git -C "$root" rev-parse --short "$2")
else
    tree_b=$root
    label_b="$(git -C "$root" rev-parse --short HEAD) + working tree"
fi

in_tree() {  # in_tree TREE ARGS...: the interpreter on TREE's code, pinned to one core
    local tree=$1
    shift
    PYTHONPATH="$tree/server" SWARMNAV_SCENARIOS="$tree/scenarios" taskset -c "$core" "$python" "$@"
}

for side in a b; do
    tree_var=tree_$side
    tree=${!tree_var}
    where=$(in_tree "$tree" -c "import swarmnav_server; print(swarmnav_server.__file__)")
    case $where in
        "$tree"/*) ;;
        *) echo "tree $tree imports swarmnav_server from $where, not its own code" >&2; exit 1 ;;
    esac
    label_var=label_$side
    echo "$side = ${!label_var}: $where"
    in_tree "$tree" -m swarmnav_server.sim.warmup >/dev/null  # compile (or load) its kernels
done

results=$tmp/results.txt
: >"$results"
for round in $(seq "$rounds"); do
    order="a b"
    if ((round % 2 == 0)); then order="b a"; fi  # ABBA: a drift in load favours neither
    for side in $order; do
        tree_var=tree_$side
        rate=$(in_tree "${!tree_var}" -m swarmnav_server.cli.bench sim --scenario "$scenario" \
            --agents "$agents" --worlds "$worlds" --seconds "$seconds" --no-scaling --json |
            "$python" -c "import json, sys; print(round(json.load(sys.stdin)['throughput']['agent_steps_per_s']))")
        echo "round $round $side: $rate agent-steps/s"
        echo "$side $rate" >>"$results"
    done
done

"$python" - "$results" "$label_a" "$label_b" <<'PY'
import statistics
import sys

rates = {"a": [], "b": []}
for line in open(sys.argv[1]):
    side, rate = line.split()
    rates[side].append(float(rate))
a, b = statistics.median(rates["a"]), statistics.median(rates["b"])
print(f"median a ({sys.argv[2]}): {a:,.0f} agent-steps/s")
print(f"median b ({sys.argv[3]}): {b:,.0f} agent-steps/s")
print(f"b / a: {b / a:.3f}")
PY
