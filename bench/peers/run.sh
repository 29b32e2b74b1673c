#!/usr/bin/env bash
# Peers, side by side: fuzzylite 6.0 (Debian, C++) and scikit-fuzzy 0.5.0 (PyPI, Python)
# against brids-fuzzy on the docs/PAPER.md §6 reward system, over one grid of (d, e) pairs.
#
# Usage (from anywhere): bash bench/peers/run.sh
# Environment:
#   CARGO_TARGET_DIR   cargo's target dir (default: <repo>/target-peers)
#   GRID_N             points per axis of the grid for fuzzylite and ours (default 101)
#   SK_GRID_N          points per axis for scikit-fuzzy, which takes ms per evaluation
#                      (default 51: every other point of the 101 grid)
#   SK_POINTS          output-universe samples for scikit-fuzzy runs (default "101 201")
#   FL_PASSES          timed passes over the grid per round, fuzzylite and ours (default 10)
#   ROUNDS             alternating rounds of ours then fuzzylite (default 5)
#   SKIP_CRITERION=1   do not run the criterion benchmark (ratios then use the grid timing)
#   SKIP_INSTALL=1     never install; fail with a message if something is missing
#
# Installs what is missing (idempotent): apt package libfuzzylite-dev (brings libfuzzylite6.0),
# and a virtual environment bench/peers/build/venv with scikit-fuzzy==0.5.0 and its
# dependencies. Everything it writes goes under bench/peers/build/ (git-ignored) and the
# cargo target dir. Results: bench/peers/build/results.md and stdout.
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
repo="$(cd "$here/../.." && pwd)"
build="$here/build"
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$repo/target-peers}"
GRID_N="${GRID_N:-101}"
SK_GRID_N="${SK_GRID_N:-51}"
SK_POINTS="${SK_POINTS:-101 201}"
FL_PASSES="${FL_PASSES:-10}"
ROUNDS="${ROUNDS:-5}"
mkdir -p "$build"

say() { printf '\n== %s\n' "$*" >&2; }
die() { printf 'run.sh: %s\n' "$*" >&2; exit 1; }
need() { command -v "$1" >/dev/null 2>&1 || die "$1 not found: $2"; }

need python3 "install Python 3 (apt-get install python3 python3-venv)"
need cargo "install the Rust toolchain (https://rustup.rs)"
need g++ "install a C++ compiler (apt-get install g++)"

# --- fuzzylite 6.0 (Debian) --------------------------------------------------------------
fl_present() { [ -f /usr/include/fl/Headers.h ] && ldconfig -p 2>/dev/null | grep -q libfuzzylite; }
if ! fl_present; then
    [ "${SKIP_INSTALL:-}" = 1 ] && die "fuzzylite missing: apt-get install libfuzzylite-dev"
    command -v apt-get >/dev/null 2>&1 ||
        die "fuzzylite missing and no apt-get: install fuzzylite 6.0 headers and library by hand"
    SUDO=""
    if [ "$(id -u)" != 0 ]; then
        command -v sudo >/dev/null 2>&1 || die "fuzzylite missing: run as root or install sudo"
        SUDO="sudo"
    fi
    say "installing libfuzzylite-dev (Debian's fuzzylite 6.0)"
    $SUDO apt-get update -qq
    DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq libfuzzylite-dev pkg-config ||
        die "apt-get could not install libfuzzylite-dev (Debian bookworm has 6.0+dfsg-6)"
    fl_present || die "libfuzzylite-dev installed but /usr/include/fl/Headers.h or the library is missing"
fi
fl_version="$(dpkg-query -W -f='${Version}' libfuzzylite-dev 2>/dev/null || echo unknown)"
case "$fl_version" in 6.0*) ;; *) echo "run.sh: warning: fuzzylite version $fl_version, not 6.0" >&2 ;; esac

# --- scikit-fuzzy 0.5.0 (PyPI) in a private venv -----------------------------------------
venv="$build/venv"
py="$venv/bin/python"
sk_ok() { [ -x "$py" ] && "$py" -c 'import skfuzzy, numpy, scipy, networkx, packaging; assert skfuzzy.__version__ == "0.5.0"' 2>/dev/null; }
if ! sk_ok; then
    [ "${SKIP_INSTALL:-}" = 1 ] && die "scikit-fuzzy 0.5.0 missing in $venv"
    say "installing scikit-fuzzy==0.5.0 into $venv"
    [ -x "$py" ] || python3 -m venv "$venv" ||
        die "python3 -m venv failed (apt-get install python3-venv)"
    "$py" -m pip install -q --disable-pip-version-check \
        scikit-fuzzy==0.5.0 numpy scipy networkx packaging ||
        die "pip could not install scikit-fuzzy==0.5.0 numpy scipy networkx packaging"
    sk_ok || die "scikit-fuzzy 0.5.0 still not importable from $py"
fi

# --- inputs ------------------------------------------------------------------------------
say "grids: ${GRID_N}x${GRID_N} (fuzzylite, ours), ${SK_GRID_N}x${SK_GRID_N} (scikit-fuzzy)"
python3 "$here/grid.py" "$GRID_N" "$build/grid.csv"
# The timed passes walk the same points in a seeded random order, as criterion's reward_fis
# does (in grid order, neighbouring points fire the same rules and branch prediction learns).
python3 "$here/grid.py" "$GRID_N" "$build/grid_shuffled.csv" --shuffle 1
python3 "$here/grid.py" "$SK_GRID_N" "$build/grid_sk.csv"
fcl="$repo/configs/fis/reward.fcl"
[ -f "$fcl" ] || die "$fcl not found"

# --- ours ----------------------------------------------------------------------------------
say "building brids (release)"
(cd "$repo" && cargo build --release -q -p brids)
brids="$CARGO_TARGET_DIR/release/brids"
"$brids" fis eval "$fcl" <"$build/grid.csv" >"$build/ours.csv" ||
    die "brids fis eval $fcl failed"

say "building the grid timer for brids-fuzzy (release)"
cargo build --release -q --manifest-path "$here/grid_timer/Cargo.toml"
timings="$build/timings.txt"
: >"$timings"

crit_ns=""
if [ "${SKIP_CRITERION:-}" != 1 ]; then
    bench_file="$(grep -l 'reward_fis' "$repo"/crates/brids-fuzzy/benches/*.rs 2>/dev/null | head -n1 || true)"
    [ -n "$bench_file" ] || die "no benchmark with id reward_fis in crates/brids-fuzzy/benches/ (SKIP_CRITERION=1 to go on without)"
    bench_name="$(basename "$bench_file" .rs)"
    # --exact: only the id reward_fis, not others that start with it (reward_fis_cpu, ...)
    say "criterion: cargo bench -p brids-fuzzy --bench $bench_name -- --exact reward_fis"
    (cd "$repo" && cargo bench -q -p brids-fuzzy --bench "$bench_name" -- --exact reward_fis) | tee "$build/criterion.txt"
    est="$CARGO_TARGET_DIR/criterion/reward_fis/new/estimates.json"
    [ -f "$est" ] || die "criterion ran but left no $est"
    crit_ns="$(python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))["median"]["point_estimate"])' "$est")"
    echo "brids-criterion ns_per_eval_median=$crit_ns" | tee -a "$timings"
fi

# --- fuzzylite ---------------------------------------------------------------------------
say "building fuzzylite_reward"
g++ -O2 -std=c++11 "$here/fuzzylite_reward.cpp" -o "$build/fuzzylite_reward" \
    $(pkg-config --cflags --libs fuzzylite 2>/dev/null || echo -lfuzzylite)
# Ours and fuzzylite alternate over rounds, so load from other processes hits both alike;
# compare.py takes each one's median over the rounds.
say "timing brids-fuzzy and fuzzylite over the grid, $ROUNDS alternating rounds of $FL_PASSES passes"
for _ in $(seq "$ROUNDS"); do
    "$CARGO_TARGET_DIR/release/brids-peers-grid-timer" "$fcl" "$build/grid_shuffled.csv" "$FL_PASSES" | tee -a "$timings"
    "$build/fuzzylite_reward" "$build/grid_shuffled.csv" "$build/fuzzylite.csv" "$FL_PASSES" | tee -a "$timings"
done

# --- scikit-fuzzy --------------------------------------------------------------------------
peers=(--peer "fuzzylite=$build/fuzzylite.csv")
for n in $SK_POINTS; do
    say "running skfuzzy_reward.py with $n output samples"
    "$py" "$here/skfuzzy_reward.py" "$build/grid_sk.csv" "$build/skfuzzy_$n.csv" --points "$n" | tee -a "$timings"
    peers+=(--peer "skfuzzy-$n=$build/skfuzzy_$n.csv")
done

# --- comparison ----------------------------------------------------------------------------
say "comparison (errors against brids-fuzzy's exact centroid)"
cargs=(--ours "$build/ours.csv" --timings "$timings" --markdown "$build/results.md")
[ -n "$crit_ns" ] && cargs+=(--criterion-ns "$crit_ns")
python3 "$here/compare.py" "${cargs[@]}" "${peers[@]}"
echo "(written to $build/results.md; machine: $(nproc) cores, $(date -u +%F))"
