#!/bin/bash
# The step's cache misses as a car sees it, each call after other work: callgrind's cache
# simulation (a fixed geometry: 32 KiB 8-way L1s, 8 MiB 16-way last level, 64-byte lines) of the
# bench's --replay-between, the recorded traces (873 steps) and the random states (2 000).
# Prints callgrind's totals over the steps (Ir instructions, I1mr/ILmr instruction-fetch misses,
# D1mr/D1mw data misses). Usage: tools/step_cache_sim.sh (from the repository root).
set -euo pipefail
bin=$(cargo bench --no-run --bench mpc_step 2>&1 | grep -o 'target/release/deps/mpc_step-[0-9a-f]*' | head -1)
out=$(mktemp)
for set in traces random; do
  flag=$([ "$set" = random ] && echo --random || true)
  valgrind --tool=callgrind --cache-sim=yes --I1=32768,8,64 --D1=32768,8,64 --LL=8388608,16,64 \
    --toggle-collect='*RolloverMpc::step*' --callgrind-out-file="$out" "$bin" --replay-between $flag \
    >/dev/null 2>&1
  echo "$set: $(grep '^events:' "$out" | cut -d' ' -f2-)"
  echo "$set: $(grep '^summary:' "$out" | cut -d' ' -f2-)"
done
rm -f "$out"
