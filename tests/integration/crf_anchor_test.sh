#!/usr/bin/env bash
# semap's CRF with its default normalisation and neighbourhood against the reference dense CRF
# (densecrf, ../shared/anchors/densecrf: built there, run beside semap by its compare.sh on the
# same 100 k-point room cloud with the same kernels): semap's labels must be at least as
# accurate as densecrf's with its own default (symmetric) normalisation. Wall times are
# printed, not checked (docs/benchmarks.md holds them).
# Usage: crf_anchor_test.sh PATH/TO/semap
set -uo pipefail
semap=$(realpath "$1")
here=$(dirname "$0")
source "$here/lib.sh"

anchor="$(shared_dir)/anchors/densecrf"
require_shared "the densecrf anchor" "$anchor/compare.sh"
expect_exit 0 "compare.sh runs both" -- "$anchor/compare.sh" "$semap" 100000 "$tmp/work"
echo "$out"
accuracy() { sed -n "s/^$1 .* accuracy \([0-9.]*\)$/\1/p" <<< "$out"; }
semap_default=$(accuracy "semap mean")
densecrf_default=$(accuracy "densecrf symmetric")
if [ -n "$semap_default" ] && [ -n "$densecrf_default" ]; then
  /usr/bin/python3 -c "import sys; sys.exit(0 if $semap_default >= $densecrf_default else 1)" && pass ||
    fail "semap's default $semap_default below densecrf's default $densecrf_default"
else
  fail "no accuracies in compare.sh's output"
fi
finish
