#!/usr/bin/env bash
# `semap serve` as a user runs it: starts on a free port, answers /healthz with the Vulkan
# device, serves the built viewer at / (checked with curl and in headless Chromium, which
# runs the page's script), refuses path tricks, and stops cleanly on SIGTERM. It is started
# from the options file `serve --print-options` wrote.
# Usage: serve_test.sh PATH/TO/semap PATH/TO/web/dist
set -uo pipefail
semap=$1
web=$2
source "$(dirname "$0")/lib.sh"

[ -f "$web/index.html" ] || { echo "FAIL: no viewer build at $web (scripts/build.sh builds it)"; exit 1; }

# Started from an options file, as a deployment would be: the port, data and viewer come from it.
"$semap" serve --port 0 --data "$tmp/data" --web "$web" --print-options > "$tmp/serve.json" ||
  { echo "FAIL: serve --print-options"; exit 1; }
"$semap" serve --options "$tmp/serve.json" > "$tmp/serve.out" 2> "$tmp/serve.err" &
pid=$!
port=""
for _ in $(seq 1 100); do
  port=$(sed -n 's|.*listening on http://127.0.0.1:\([0-9]*\)/.*|\1|p' "$tmp/serve.out")
  [ -n "$port" ] && break
  kill -0 $pid 2>/dev/null || break
  sleep 0.1
done
if [ -z "$port" ]; then
  echo "FAIL: server did not start: $(cat "$tmp/serve.err")"
  exit 1
fi
base="http://127.0.0.1:$port"
[ -d "$tmp/data" ] && pass || fail "data directory created"

health=$(curl -s -w '\n%{http_code}' "$base/healthz")
expect_contains "$health" $'\n200' "/healthz answers 200"
expect_contains "$health" '"status":"ok"' "/healthz status ok"
expect_contains "$health" '"vulkan_device":"' "/healthz names the Vulkan device"
expect_contains "$health" '"version":"' "/healthz has the version"
device=$("$semap" devices --json | sed -n 's/.*"picked": \([0-9]*\).*/\1/p')
[ -n "$device" ] && pass || fail "devices --json names the picked device"

index=$(curl -s -w '\n%{http_code}' "$base/")
expect_contains "$index" $'\n200' "/ answers 200"
expect_contains "$index" "<title>semap</title>" "/ is the viewer's page"
headers=$(curl -s -D - -o /dev/null "$base/")
expect_contains "$headers" "Content-Security-Policy" "/ has a CSP header"
asset=$(grep -o 'assets/[^"]*\.js' "$web/index.html" | head -1)
code=$(curl -s -o /dev/null -w '%{http_code}' "$base/$asset")
[ "$code" = 200 ] && pass || fail "viewer script $asset: $code"

for bad in "/../etc/passwd" "/%2e%2e/%2e%2e/etc/passwd" "/assets%2F..%2F..%2Fetc%2Fpasswd"; do
  code=$(curl -s --path-as-is -o /dev/null -w '%{http_code}' "$base$bad")
  [ "$code" = 400 ] && pass || fail "$bad answered $code, expected 400"
done
code=$(curl -s -o /dev/null -w '%{http_code}' "$base/no-such-file.js")
[ "$code" = 404 ] && pass || fail "missing file answered $code"

# A real browser runs the page's script, which fills in the server's state from /healthz.
dom=$(timeout 60 chromium --headless --no-sandbox --disable-gpu --disable-quic --no-first-run \
  --disable-background-networking --disable-component-update --disable-sync \
  --user-data-dir="$tmp/chromium" --virtual-time-budget=10000 --dump-dom "$base/" 2>/dev/null)
expect_contains "$dom" 'data-testid="server-state">ok<' "the page shows the server state in Chromium"
expect_contains "$dom" 'data-testid="server-device">' "the page shows the device"

kill -TERM $pid
status=0
for _ in $(seq 1 50); do kill -0 $pid 2>/dev/null || break; sleep 0.1; done
if kill -0 $pid 2>/dev/null; then fail "server still running 5 s after SIGTERM"; kill -9 $pid; fi
wait $pid || status=$?
[ $status -eq 0 ] && pass || fail "server exit status $status after SIGTERM"

finish
