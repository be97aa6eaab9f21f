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

finish() {
  echo "$passed passed, $failed failed"
  [ "$failed" -eq 0 ]
}

tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
