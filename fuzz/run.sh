#!/usr/bin/env bash
# Fuzz brids-fuzzy's FCL reader (target fcl_parse) for SECONDS (default 300) at low priority.
# Usage: bash fuzz/run.sh [SECONDS] [extra libFuzzer flags...]
# Seeds the corpus (fuzz/corpus/fcl_parse, git-ignored) from configs/fis/*.fcl and the
# regression inputs in crates/brids-fuzzy/tests/fuzz_regressions/; crashes land in
# fuzz/artifacts/fcl_parse/. See fuzz/README.md.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
repo="$(cd "$here/.." && pwd)"
secs="${1:-300}"
shift || true
command -v cargo-fuzz >/dev/null 2>&1 ||
    { echo "fuzz/run.sh: cargo-fuzz missing: cargo install cargo-fuzz" >&2; exit 1; }
corpus="$here/corpus/fcl_parse"
mkdir -p "$corpus"
for f in "$repo"/configs/fis/*.fcl "$repo"/crates/brids-fuzzy/tests/fuzz_regressions/*; do
    [ -f "$f" ] && cp -n "$f" "$corpus/seed-$(basename "$f")"
done
cd "$here"
# cargo-fuzz needs nightly flags (-Z sanitizer); RUSTC_BOOTSTRAP=1 lets a stable toolchain
# accept them. nice: the fuzzer takes a whole core that others may need.
RUSTC_BOOTSTRAP=1 exec nice -n 19 cargo fuzz run \
    --target-dir "${CARGO_TARGET_DIR:-$repo/target-peers}/fuzz" \
    fcl_parse "$corpus" -- -max_total_time="$secs" -max_len=8192 -dict="$here/fcl.dict" "$@"
