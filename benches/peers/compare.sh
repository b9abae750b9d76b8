#!/usr/bin/env bash
# arlpipe's DDQN step against JAX's same step (benches/peers/jax_ddqn_step.py), on one pinned
# core, in interleaved rounds, so a new CPU's comparison is one command:
#
#   benches/peers/compare.sh [ROUNDS] [CORE]      # default 2 rounds on core 0
#
# Needs a Python with jax and optax (PYTHON, default `python3`; `pip install jax optax`).
# Optional and not part of CI. Prints each round's lines and, per size, the best of the
# rounds and the ratio JAX / arlpipe (above 1: arlpipe faster).
set -euo pipefail
cd "$(dirname "$0")/../.."
rounds="${1:-2}"
core="${2:-0}"
python="${PYTHON:-python3}"
log="$(mktemp)"
trap 'rm -f "$log"' EXIT
cargo bench --bench learn --no-run >/dev/null 2>&1
for r in $(seq 1 "$rounds"); do
    echo "round $r"
    taskset -c "$core" cargo bench --bench learn -- ddqn_step --warm-up-time 1 --measurement-time 1 2>&1 \
        | grep -E '^ddqn_step/(po|lf)_[0-9x]+: ' | tee -a "$log"
    taskset -c "$core" "$python" benches/peers/jax_ddqn_step.py | tee -a "$log"
done
echo "best of $rounds rounds (ms on-CPU per step):"
for size in po_20x20x3 lf_12x100x3; do
    ours=$(grep "^ddqn_step/$size: " "$log" | sed -E 's/.*: ([0-9.]+) ms.*/\1/' | sort -g | head -1)
    full=$(grep "^jax ddqn_step/$size: " "$log" | sed -E 's/.*full ([0-9.]+) ms.*/\1/' | sort -g | head -1)
    compiled=$(grep "^jax ddqn_step/$size: " "$log" | sed -E 's/.*compiled ([0-9.]+) ms.*/\1/' | sort -g | head -1)
    awk -v s="$size" -v o="$ours" -v f="$full" -v c="$compiled" \
        'BEGIN { printf "%-12s arlpipe %.3f  jax full %.3f (%.2fx)  jax compiled %.3f (%.2fx)\n", s, o, f, f / o, c, c / o }'
done
