#!/usr/bin/env bash
# Runs every fuzz target (or those named) for SECONDS each: `bash fuzz/run.sh [SECONDS] [TARGET...]`.
# Installs the nightly toolchain and cargo-fuzz when missing (or prints "skipped: ..." and exits 0
# when it cannot), builds the targets in their own target dir, seeds fuzz/corpus/ from the
# generator (crates/uavsafe-cli/examples/fuzz_corpus.rs) on first use, and prints one line per
# target: executions, exec/s, peak RSS, crashes. A crash (panic, timeout, out of memory) leaves its
# input in fuzz/artifacts/TARGET/ and makes the script exit 1.
set -uo pipefail
cd "$(dirname "$0")/.."

SECONDS_EACH="${1:-30}"
shift || true
CACHE="${UAVSAFE_CACHE:-$HOME/.cache/uavsafe}"
WORKSPACE_TARGET="${CARGO_TARGET_DIR:-$CACHE/target}"
FUZZ_TARGET="${UAVSAFE_FUZZ_TARGET_DIR:-$CACHE/fuzz-target}"
# Per input: 2 GiB RSS (an AEDAT packet may decompress to 256 MiB, its events as much again) and
# 10 s (a parser that hangs is a crash).
RSS_MB="${UAVSAFE_FUZZ_RSS_MB:-2048}"
TIMEOUT_S="${UAVSAFE_FUZZ_TIMEOUT_S:-10}"
NICE="${UAVSAFE_FUZZ_NICE:-15}"

if ! cargo +nightly --version >/dev/null 2>&1; then
  if ! command -v rustup >/dev/null 2>&1 || ! rustup toolchain install nightly --profile minimal >/dev/null 2>&1; then
    echo "skipped: the fuzz pass (no nightly toolchain, and rustup could not install one)"
    exit 0
  fi
fi
if ! cargo +nightly fuzz --version >/dev/null 2>&1; then
  if ! cargo install cargo-fuzz --locked >/dev/null 2>&1; then
    echo "skipped: the fuzz pass (cargo-fuzz did not install)"
    exit 0
  fi
fi

# The sanitizer is off: every crate fuzzed is safe Rust (over verified flatbuffers, and checked
# reads of the IMU tables), and an AddressSanitizer build of burn/tract on 2 cores would cost
# more than the fuzzing. Wraps are caught by the overflow checks fuzz/Cargo.toml turns on for the
# project's crates.
FUZZ=(cargo +nightly fuzz)
FLAGS=(-s none --target-dir "$FUZZ_TARGET")
# A cold nightly build of burn and tract takes most of an hour on 2 cores: past the budget the
# pass is skipped, and the next run resumes the build from what this one finished.
BUILD_S="${UAVSAFE_FUZZ_BUILD_S:-1800}"
CARGO_TARGET_DIR="$FUZZ_TARGET" timeout "$BUILD_S" nice -n "$NICE" "${FUZZ[@]}" build "${FLAGS[@]}" >"$CACHE/fuzz-build.log" 2>&1
build=$?
if [ "$build" = 124 ]; then
  echo "skipped: the fuzz pass (the targets' build passed its ${BUILD_S} s budget; the next run resumes it)"
  exit 0
elif [ "$build" != 0 ]; then
  tail -30 "$CACHE/fuzz-build.log"
  echo "fuzz: the targets do not build (log: $CACHE/fuzz-build.log)"
  exit 1
fi
mapfile -t ALL < <(CARGO_TARGET_DIR="$FUZZ_TARGET" "${FUZZ[@]}" list)
TARGETS=("$@")
[ "${#TARGETS[@]}" -gt 0 ] || TARGETS=("${ALL[@]}")

if [ ! -d fuzz/corpus ] || [ -z "$(ls -A fuzz/corpus 2>/dev/null)" ]; then
  echo "fuzz: writing the seed corpus into fuzz/corpus"
  CARGO_TARGET_DIR="$WORKSPACE_TARGET" nice -n 10 cargo run --release -q -p uavsafe-cli \
    --example fuzz_corpus -- fuzz/corpus || echo "fuzz: the corpus generator failed; seeds of fuzz/seeds only"
fi

status=0
printf '%-18s %12s %9s %9s %s\n' target executions exec/s peak_MiB result
for t in "${TARGETS[@]}"; do
  mkdir -p "fuzz/corpus/$t" "fuzz/artifacts/$t"
  seeds=()
  [ -d "fuzz/seeds/$t" ] && seeds=("fuzz/seeds/$t")
  log="$CACHE/fuzz-$t.log"
  CARGO_TARGET_DIR="$FUZZ_TARGET" nice -n "$NICE" "${FUZZ[@]}" run "${FLAGS[@]}" "$t" \
    "fuzz/corpus/$t" "${seeds[@]}" -- \
    -max_total_time="$SECONDS_EACH" -rss_limit_mb="$RSS_MB" -timeout="$TIMEOUT_S" \
    -max_len=65536 -print_final_stats=1 -artifact_prefix="fuzz/artifacts/$t/" >"$log" 2>&1
  rc=$?
  runs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$log" | grep -o '[0-9]*$' | tail -1)
  speed=$(grep -o 'stat::average_exec_per_sec: *[0-9]*' "$log" | grep -o '[0-9]*$' | tail -1)
  rss=$(grep -o 'stat::peak_rss_mb: *[0-9]*' "$log" | grep -o '[0-9]*$' | tail -1)
  result=ok
  if [ "$rc" -ne 0 ]; then
    result="CRASH (rc $rc; log $log; inputs in fuzz/artifacts/$t/)"
    status=1
  fi
  printf '%-18s %12s %9s %9s %s\n' "$t" "${runs:-?}" "${speed:-?}" "${rss:-?}" "$result"
done
exit "$status"
