#!/usr/bin/env bash
# Fuzz one reader with afl.rs: tests/fuzz/run.sh TARGET EXECUTIONS [MAX_SECONDS]
# TARGET: c3d trc storage osim setup session loadcell. Stops after EXECUTIONS executions
# (afl -E) or MAX_SECONDS (afl -V, default 3600), whichever comes first, on one core.
# Seeds are copied from ../shared/data (and the repo's session files) at run time into
# $FUZZ_WORK (default /tmp/gaitlab-fuzz); nothing of them is committed.
# Writes tests/fuzz/results/TARGET.json: executions, crashes, hangs (> 1 s), the largest
# allocation and live peak over afl's queue (replayed), wall time.
set -euo pipefail

main() {
cd "$(dirname "$0")/../.."
ROOT=$PWD
TARGET=${1:?usage: run.sh TARGET EXECUTIONS [MAX_SECONDS]}
EXECS=${2:?usage: run.sh TARGET EXECUTIONS [MAX_SECONDS]}
MAX_S=${3:-3600}
DATA=${GAITLAB_DATA:-$ROOT/../shared/data}
WORK=${FUZZ_WORK:-/tmp/gaitlab-fuzz}/$TARGET
export CARGO_TARGET_DIR=${CARGO_TARGET_DIR:-$ROOT/target}/afl
BUILT=$CARGO_TARGET_DIR/release/gaitlab-fuzz
BIN=$WORK/gaitlab-fuzz # a copy: a rebuild during the run does not touch it

command -v cargo-afl >/dev/null || cargo install cargo-afl --locked
[ -n "${FUZZ_NO_BUILD:-}" ] || cargo afl build --release -p gaitlab-pipeline --features fuzz-afl --bin gaitlab-fuzz

# seeds: files of the target's kind, plus the first lines / bytes of each, so that afl has
# small fast inputs to start from
seeds() {
  case $TARGET in
    c3d) find "$DATA" -iname '*.c3d' ;;
    trc) find "$DATA" -iname '*.trc' ;;
    storage) find "$DATA" -iname '*.mot' -o -iname '*.sto' ;;
    osim) find "$DATA" -iname '*.osim' ;;
    setup) find "$DATA" -iname '*.xml' ;;
    session) find "$ROOT/configs" -name '*.toml' ;;
    loadcell) find "$DATA" -iname '*.csv' ;;
    *) echo "unknown target $TARGET" >&2; exit 2 ;;
  esac
}
rm -rf "$WORK"; mkdir -p "$WORK/in"
cp "$BUILT" "$BIN"
i=0
while IFS= read -r f; do
  i=$((i + 1))
  # whole files: up to 64 kB (afl runs faster on small inputs), 1 MB for the XML readers
  # that need a whole document
  max=65536
  case $TARGET in osim | setup | session) max=1000000 ;; esac
  [ "$(stat -c %s "$f")" -le $max ] && cp "$f" "$WORK/in/full$i"
  case $TARGET in
    c3d) head -c 12288 "$f" >"$WORK/in/head$i" ;;
    trc | storage | loadcell) head -n 40 "$f" >"$WORK/in/head$i" ;;
  esac
done < <(seeds | sort)
[ "$(ls "$WORK/in" | wc -l)" -gt 0 ] || { echo "no seeds for $TARGET under $DATA" >&2; exit 1; }

export AFL_NO_UI=1 AFL_SKIP_CPUFREQ=1 AFL_NO_AFFINITY=1 AFL_I_DONT_CARE_ABOUT_MISSING_CRASHES=1
export AFL_SKIP_CRASHES=1 AFL_IGNORE_SEED_PROBLEMS=1
t0=$(date +%s)
cargo afl fuzz -i "$WORK/in" -o "$WORK/out" -t 1000 -E "$EXECS" -V "$MAX_S" -- "$BIN" "$TARGET" \
  >"$WORK/afl.log" 2>&1 || { tail -30 "$WORK/afl.log" >&2; exit 1; }
wall=$(($(date +%s) - t0))
stats=$WORK/out/default/fuzzer_stats
field() { awk -v k="$1" '$1 == k {print $3}' "$stats"; }
replay=$("$BIN" replay "$TARGET" "$WORK/out/default/queue")

cat >"tests/fuzz/results/$TARGET.json" <<JSON
{
  "target": "$TARGET",
  "fuzzer": "afl.rs $(cargo afl --version 2>/dev/null | awk '{print $2}') (AFL++), persistent mode, -t 1000 ms",
  "executions": $(field execs_done),
  "crashes": $(field saved_crashes),
  "hangs": $(field saved_hangs),
  "corpus": $(field corpus_count),
  "edges_found": $(field edges_found),
  "wall_s": $wall,
  "queue_replay": $replay
}
JSON
cat "tests/fuzz/results/$TARGET.json"
find "$WORK/out/default/crashes" "$WORK/out/default/hangs" -name "id:*" | sed "s/^/finding: /"
}

main "$@"
