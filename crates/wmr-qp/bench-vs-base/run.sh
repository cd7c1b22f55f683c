#!/usr/bin/env bash
# Today's dual active-set solver against the one of a base commit (default
# 51135d3, the solver before the wmr-qp crate), built side by side into one
# harness and run on the same recorded instances of `wmr-mpc bench`:
#   1. checks the base commit out into a temporary git worktree
#      (target/bench-vs-base/base, removed at the end);
#   2. builds the harness (release; base/ compiles the base solver from that
#      worktree, src/main.rs records the instances with today's wmr-mpc);
#   3. times both solvers, interleaved instance by instance, and one whole
#      replay each per pass, the passes going over all recordings (`time`);
#   4. counts their instructions with callgrind, one replay of every class
#      and N per solver (`count`), which a noisy machine cannot disturb.
# Usage: crates/wmr-qp/bench-vs-base/run.sh [--passes P] [--no-callgrind]
# Environment: BASE=<commit> to compare with another commit.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
repo="$(git -C "$here" rev-parse --show-toplevel)"
base="${BASE:-51135d3}"
passes=60
callgrind=1
while [ $# -gt 0 ]; do
  case "$1" in
    --passes) passes="$2"; shift 2 ;;
    --no-callgrind) callgrind=0; shift ;;
    *) echo "unknown argument $1" >&2; exit 2 ;;
  esac
done
work="$repo/target/bench-vs-base"
wt="$work/base"
mkdir -p "$work"
git -C "$repo" worktree remove --force "$wt" 2>/dev/null || rm -rf "$wt"
# --force: also if a worktree of that path is still registered (removed by
# hand); no `worktree prune`, which would touch other worktrees' records.
git -C "$repo" worktree add --force --detach --quiet "$wt" "$base"
trap 'git -C "$repo" worktree remove --force "$wt"' EXIT

cargo build --release --quiet --manifest-path "$here/Cargo.toml" --target-dir "$work/target"
bin="$work/target/release/bench-vs-base"

echo "# Dual active set: today ($(git -C "$repo" rev-parse --short HEAD)$(git -C "$repo" diff --quiet HEAD -- crates/wmr-qp || echo ', uncommitted changes')) against $base"
echo
echo "- command: \`crates/wmr-qp/bench-vs-base/run.sh --passes $passes\`"
echo "- machine: $(nproc) cores (nproc), $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //'), load average $(cut -d' ' -f1-3 /proc/loadavg)"
echo "- instances: the per-axis QPs of a 30 s closed loop (600 steps, both axes) per class and N, as \`wmr-mpc bench\` records them; both solvers warm, shifted by one stage, as fl-mpc sets them up; median and p99: time = fastest of the passes per instance, the two solvers interleaved instance by instance; mean: the fastest whole replay of the 1200 instances per solver, divided by 1200"
echo
"$bin" time --passes "$passes"

if [ "$callgrind" = 1 ] && command -v valgrind >/dev/null; then
  echo
  echo "Instructions per solve (callgrind, one replay of the 1200 instances, inside the replay loop only):"
  echo
  echo "| class | N | base | new | base/new |"
  echo "|---|---:|---:|---:|---:|"
  for class in bounds saturation; do
    for n in 10 20 50; do
      declare -A ir=()
      for which in base new; do
        out="$work/callgrind.$class.$n.$which"
        valgrind --tool=callgrind --callgrind-out-file="$out" \
          --toggle-collect="*replay_$which*" "$bin" count "$class" "$n" "$which" >/dev/null 2>&1
        ir[$which]=$(awk '/^summary:/ {print $2}' "$out")
      done
      awk -v c="$class" -v n="$n" -v b="${ir[base]}" -v w="${ir[new]}" \
        'BEGIN { printf "| %s | %d | %.0f | %.0f | %.2fx |\n", c, n, b / 1200, w / 1200, b / w }'
    done
  done
fi
