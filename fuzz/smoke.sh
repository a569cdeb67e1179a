#!/usr/bin/env bash
# Smoke run of every fuzz target: builds them all, then runs each target listed in
# fuzz/Cargo.toml for SECONDS (default 20) on a temporary copy of its seeds (fuzz/seeds/TARGET).
# A crash, a leak, a timeout or an out-of-memory fails the script with the target's name.
# Needs cargo-fuzz (`cargo install cargo-fuzz`); RUSTC_BOOTSTRAP=1 lets the stable toolchain
# take the sanitizer flags.
set -euo pipefail
cd "$(dirname "$0")"
seconds="${1:-20}"
export RUSTC_BOOTSTRAP=1
# SMOKE_SKIP: a target to leave out (one name), for a target with an open finding
# (docs/security.md): none today.
skip="${SMOKE_SKIP:-}"
targets=$(sed -n 's/^name = "\(.*\)"$/\1/p' Cargo.toml | grep -v '^cogstereo-fuzz$' | grep -vxF -e "$skip")
cargo fuzz build
corpus_root=$(mktemp -d)
trap 'rm -rf "$corpus_root"' EXIT
failed=()
for t in $targets; do
  mkdir -p "$corpus_root/$t"
  [ -d "seeds/$t" ] && cp seeds/"$t"/* "$corpus_root/$t/"
  echo "== fuzz $t for ${seconds}s"
  # -rss_limit_mb: the limits under test keep every input far below it. -malloc_limit_mb lets
  # through one known allocation of up to 4 GiB of untouched address space: the mcap crate
  # reserves a string's claimed u32 length before reading it (docs/security.md, "The mcap crate's findings", 1).
  if ! cargo fuzz run "$t" "$corpus_root/$t" -- -max_total_time="$seconds" -rss_limit_mb=2048 -malloc_limit_mb=4200 \
      -timeout=10 -print_final_stats=1 2>"$corpus_root/$t.log"; then
    tail -n 40 "$corpus_root/$t.log" >&2
    failed+=("$t")
  else
    grep -E '^stat::number_of_executed_units|^Done' "$corpus_root/$t.log" || true
  fi
done
if [ ${#failed[@]} -gt 0 ]; then
  echo "error: fuzz targets failed: ${failed[*]} (their crash inputs are in fuzz/artifacts/)" >&2
  exit 1
fi
echo "all fuzz targets ran ${seconds}s without a finding"
