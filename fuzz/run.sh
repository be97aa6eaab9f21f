#!/usr/bin/env bash
# Runs one libFuzzer harness as a test: replays every committed input (fuzz/corpus/NAME and
# fuzz/regressions/NAME) once, then fuzzes for SECONDS (the environment's SEMAP_FUZZ_SECONDS
# wins; default 30) starting from them. New interesting inputs go to a scratch folder, not into the repository. A finding
# fails the test; its input is kept in findings/NAME/ under the current folder.
# Usage: fuzz/run.sh HARNESS NAME [SECONDS]
set -euo pipefail
harness=$1
name=$2
here=$(cd "$(dirname "$0")" && pwd)
seconds=${SEMAP_FUZZ_SECONDS:-${3:-30}}

scratch=$(mktemp -d)
trap 'rm -rf "$scratch"' EXIT
# Harnesses that need files make them under TMPDIR; this run's scratch folder holds them.
export TMPDIR=$scratch
findings=$PWD/findings/$name
mkdir -p "$findings" "$scratch/corpus"

inputs=("$here/corpus/$name")
[ -d "$here/regressions/$name" ] && inputs+=("$here/regressions/$name")
options=(-timeout=10 -rss_limit_mb=2048 -artifact_prefix="$findings/" -print_final_stats=1)
[ -f "$here/dictionaries/$name.dict" ] && options+=(-dict="$here/dictionaries/$name.dict")

report() {
  echo "fuzz $name: FINDING. Inputs that fail are in $findings/:" >&2
  ls -l "$findings" >&2 || true
  echo "Reproduce with: $harness FILE. Once fixed, add the file to fuzz/regressions/$name/." >&2
  exit 1
}

echo "fuzz $name: replaying $(find "${inputs[@]}" -type f | wc -l) committed inputs"
"$harness" "${options[@]}" -runs=0 "${inputs[@]}" > "$scratch/replay.log" 2>&1 ||
  { tail -n 60 "$scratch/replay.log" >&2; report; }

echo "fuzz $name: fuzzing for $seconds s"
"$harness" "${options[@]}" -max_total_time="$seconds" "$scratch/corpus" "${inputs[@]}" \
  > "$scratch/fuzz.log" 2>&1 || { tail -n 60 "$scratch/fuzz.log" >&2; report; }
grep -E '^stat::number_of_executed_units|^#[0-9]+.*DONE' "$scratch/fuzz.log" | tail -n 2 || true
echo "fuzz $name: no finding; $(find "$scratch/corpus" -type f | wc -l) new inputs explored"
