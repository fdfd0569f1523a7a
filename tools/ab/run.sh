#!/usr/bin/env bash
# Interleaved A/B of the whole MPC step: the rollcore of git revision REV (default: HEAD~1)
# against the working tree's, stepped alternately on the same 10 000 random states, hot and
# after other work. Both calls of a pair see the same load, so the ratio
# holds on a loaded VM where two separate bench runs minutes apart do not.
#   tools/ab/run.sh [REV]
set -euo pipefail
root="$(cd "$(dirname "$0")/../.." && pwd)"
rev="${1:-HEAD~1}"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
mkdir -p "$work/old" "$work/ab/src"
git -C "$root" archive "$rev" crates/rollcore/src | tar -x -C "$work/old" --strip-components=2
cat > "$work/old/Cargo.toml" <<TOML
[package]
name = "rollcore_old"
version = "0.1.0"
edition = "2021"
[dependencies]
nalgebra = "0.35"
clarabel = "0.11"
thiserror = "2"
TOML
cat > "$work/ab/Cargo.toml" <<TOML
[package]
name = "ab"
version = "0.1.0"
edition = "2021"
[dependencies]
rollcore = { path = "$root/crates/rollcore" }
rollcore_old = { path = "$work/old" }
[profile.release]
opt-level = 3
lto = "thin"
codegen-units = 1
TOML
cp "$root/tools/ab/main.rs" "$root/benches/common.rs" "$work/ab/src/"
cp "$root/Cargo.lock" "$work/ab/Cargo.lock"
echo "old: $(git -C "$root" rev-parse --short "$rev"), new: the working tree"
cargo run --quiet --release --manifest-path "$work/ab/Cargo.toml"
