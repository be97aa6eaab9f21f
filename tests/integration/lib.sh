# Helpers for the shell integration tests: assertions that say what failed, and a counter
# that ends the test with "N passed, M failed".
passed=0
failed=0

pass() { passed=$((passed + 1)); }
fail() { failed=$((failed + 1)); echo "FAIL: $*" >&2; }

# expect_exit CODE DESCRIPTION -- COMMAND...: runs the command, checks its exit code, keeps
# its stdout in $out and stderr in $err.
expect_exit() {
  local want=$1 what=$2; shift 3
  local status=0
  out=$("$@" 2>"$tmp/stderr") || status=$?
  err=$(cat "$tmp/stderr")
  if [ "$status" -eq "$want" ]; then pass; else fail "$what: exit $status, expected $want (stderr: ${err:0:300})"; fi
}

# expect_contains HAYSTACK NEEDLE DESCRIPTION
# (A here-string, not a pipe: grep -q stops at the first match, and under pipefail the
# writer's SIGPIPE on a long haystack would turn a match into a failure.)
expect_contains() {
  if grep -qF -- "$2" <<< "$1"; then pass; else fail "$3: '${2}' not in: ${1:0:400}"; fi
}

# Third-party data beside the repository (../shared, or SEMAP_SHARED_DIR): absent, a test
# skips with the reason (exit 77, CTest's SKIP_RETURN_CODE), except under CI (CI=true),
# where the data is provided and its absence fails.
shared_dir() { echo "${SEMAP_SHARED_DIR:-$(cd "$(dirname "${BASH_SOURCE[0]}")/../../.." && pwd)/shared}"; }
missing_shared() {  # missing_shared WHAT PATH: prints why; returns 0 when the caller must skip
  local reason="$1 not found at $2 (third-party data: set SEMAP_SHARED_DIR to the shared data folder)"
  if [ "${CI:-}" = "true" ]; then fail "$reason"; return 1; fi
  echo "SKIP: $reason"
  return 0
}
# require_shared WHAT PATH: the whole test needs it.
require_shared() {
  [ -e "$2" ] && return 0
  if missing_shared "$1" "$2"; then exit 77; fi
  finish
  exit 1
}

finish() {
  echo "$passed passed, $failed failed"
  [ "$failed" -eq 0 ]
}

tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
