#!/usr/bin/env bash
# `semap serve --trusted-proxy` behind a real nginx on loopback, configured as the README
# shows: an upload, the live stream (a WebSocket through the proxy) and a snapshot download
# pass through it, and the per-client request limit tells two clients of the proxy apart
# (they connect from 127.0.0.2 and 127.0.0.3; nginx forwards X-Forwarded-For). Without
# --trusted-proxy the header changes nothing: the proxy's clients share one budget; and a
# peer that is not a trusted proxy cannot pick its identity with the header.
# Usage: proxy_test.sh PATH/TO/semap
set -uo pipefail
semap=$1
source "$(dirname "$0")/lib.sh"
nginx=$(command -v nginx || echo /usr/sbin/nginx)
[ -x "$nginx" ] || { fail "nginx not installed (scripts/install-deps.sh installs it)"; finish; exit 1; }

free_port() { python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])'; }

# start_semap NAME ARGS...: serves on a free port; sets $port and $pid.
start_semap() {
  local name=$1; shift
  "$semap" serve --port 0 --data "$tmp/$name" --no-demo --max-request-rate 0.2 \
    --request-burst 4 "$@" > "$tmp/$name.out" 2> "$tmp/$name.err" &
  pid=$!
  port=""
  for _ in $(seq 1 100); do
    port=$(sed -n 's|.*listening on http://127.0.0.1:\([0-9]*\)/.*|\1|p' "$tmp/$name.out")
    [ -n "$port" ] && return 0
    kill -0 $pid 2>/dev/null || break
    sleep 0.1
  done
  fail "semap serve did not start: $(cat "$tmp/$name.err")"; finish; exit 1
}

# start_nginx UPSTREAM_PORT: the proxy on a free port ($proxy); its config is the README's.
start_nginx() {
  proxy=$(free_port)
  mkdir -p "$tmp/nginx"
  cat > "$tmp/nginx/nginx.conf" <<CONF
daemon off;
pid $tmp/nginx/nginx.pid;
error_log $tmp/nginx/error.log warn;
events {}
http {
  access_log off;
  client_body_temp_path $tmp/nginx/body;
  proxy_temp_path $tmp/nginx/proxy;
  fastcgi_temp_path $tmp/nginx/fastcgi;
  uwsgi_temp_path $tmp/nginx/uwsgi;
  scgi_temp_path $tmp/nginx/scgi;
  map \$http_upgrade \$connection_upgrade { default upgrade; '' close; }
  server {
    listen 127.0.0.1:$proxy;
    client_max_body_size 0;
    location / {
      proxy_pass http://127.0.0.1:$1;
      proxy_http_version 1.1;
      proxy_set_header Host \$host;
      proxy_set_header Upgrade \$http_upgrade;
      proxy_set_header Connection \$connection_upgrade;
      proxy_set_header X-Forwarded-For \$proxy_add_x_forwarded_for;
      proxy_set_header X-Forwarded-Proto \$scheme;
      proxy_request_buffering off;
      proxy_buffering off;
      proxy_read_timeout 1h;
    }
  }
}
CONF
  "$nginx" -c "$tmp/nginx/nginx.conf" -p "$tmp/nginx" 2> "$tmp/nginx/start.err" &
  nginx_pid=$!
  for _ in $(seq 1 50); do
    curl -s -o /dev/null "http://127.0.0.1:$proxy/healthz" && return 0
    sleep 0.1
  done
  fail "nginx did not start: $(cat "$tmp/nginx/start.err" "$tmp/nginx/error.log" 2>/dev/null)"
  finish; exit 1
}

# status_from ADDRESS URL: the HTTP status of a GET made from that loopback address.
status_from() { curl -s -o /dev/null -w '%{http_code}' --interface "$1" "$2"; }

# Requests from ADDRESS until one is refused (429); prints how many were answered 200.
answered_before_refusal() {
  local n=0 code
  for _ in $(seq 1 20); do
    code=$(curl -s -o /dev/null -w '%{http_code}' --interface "$1" "${@:3}" "$2")
    [ "$code" = 429 ] && break
    n=$((n + 1))
  done
  echo $n
}

# A short synthetic clip to upload.
"$semap" synth --scene indoor --trajectory loop --frames 90 --width 320 --height 240 -q \
  -o "$tmp/clip" > /dev/null
video=$(ls "$tmp/clip"/video.* | head -1)

start_semap trusted --trusted-proxy 127.0.0.1
semap_pid=$pid; semap_port=$port
start_nginx "$semap_port"
base="http://127.0.0.1:$proxy"

# Upload through the proxy, from its own client address.
created=$(curl -s --interface 127.0.0.5 --data-binary @"$video" -H 'Content-Type: video/mp4' \
  --url-query name=clip.mp4 --url-query "calibration@$tmp/clip/calib.json" \
  "$base/api/v1/sessions")
id=$(sed -n 's/.*"id": *"\([^"]*\)".*/\1/p' <<< "$created")
[ -n "$id" ] && pass || fail "upload through nginx: $created"
state=""
for _ in $(seq 1 120); do
  [ -n "$id" ] || break
  state=$(curl -s --interface 127.0.0.5 "$base/api/v1/sessions/$id" | sed -n 's/.*"state": *"\([a-z]*\)".*/\1/p')
  [ "$state" = done ] || [ "$state" = failed ] && break
  sleep 5
done
[ "$state" = done ] && pass || fail "the session through nginx ended '$state'"

# The stream: a WebSocket upgrade through nginx, and the map's first messages.
ws=$(python3 - "$proxy" "$id" <<'PY'
import base64, os, socket, sys
port, sid = int(sys.argv[1]), sys.argv[2]
s = socket.create_connection(("127.0.0.1", port), timeout=20, source_address=("127.0.0.6", 0))
key = base64.b64encode(os.urandom(16)).decode()
s.sendall((f"GET /api/v1/sessions/{sid}/stream HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\n"
           f"Upgrade: websocket\r\nConnection: Upgrade\r\nSec-WebSocket-Key: {key}\r\n"
           "Sec-WebSocket-Version: 13\r\n\r\n").encode())
data = b""
while b"\r\n\r\n" not in data:
    data += s.recv(4096)
head, rest = data.split(b"\r\n\r\n", 1)
print(head.split(b"\r\n")[0].decode())
frames, buffer = 0, rest
while frames < 3:  # Hello, the status, a keyframe chunk or more
    while len(buffer) < 2:
        buffer += s.recv(65536)
    length = buffer[1] & 0x7F
    offset = 2
    if length == 126:
        while len(buffer) < 4: buffer += s.recv(65536)
        length, offset = int.from_bytes(buffer[2:4], "big"), 4
    elif length == 127:
        while len(buffer) < 10: buffer += s.recv(65536)
        length, offset = int.from_bytes(buffer[2:10], "big"), 10
    while len(buffer) < offset + length:
        buffer += s.recv(65536)
    if buffer[0] & 0x0F == 2:
        frames += 1
    buffer = buffer[offset + length:]
print(f"{frames} binary frames")
PY
)
expect_contains "$ws" "HTTP/1.1 101" "the WebSocket upgrade passes through nginx"
expect_contains "$ws" "3 binary frames" "stream messages arrive through nginx"

# A snapshot through the proxy is the server's own file.
curl -s --interface 127.0.0.5 -o "$tmp/proxied.ply" "$base/api/v1/sessions/$id/map.ply"
curl -s -o "$tmp/direct.ply" "http://127.0.0.1:$semap_port/api/v1/sessions/$id/map.ply"
if [ -s "$tmp/direct.ply" ] && cmp -s "$tmp/proxied.ply" "$tmp/direct.ply"; then pass; else
  fail "map.ply through nginx differs from the server's"; fi

# Two clients of the proxy: one spends its request budget, the other still has its own.
a=$(answered_before_refusal 127.0.0.2 "$base/api/v1/sessions")
[ "$a" -ge 3 ] && [ "$a" -lt 20 ] && pass || fail "client 127.0.0.2 was answered $a times before 429"
code=$(status_from 127.0.0.3 "$base/api/v1/sessions")
[ "$code" = 200 ] && pass || fail "client 127.0.0.3 behind the same proxy got $code"
# A direct peer that is not a trusted proxy: its X-Forwarded-For names nobody.
n=0
for i in $(seq 1 20); do
  code=$(curl -s -o /dev/null -w '%{http_code}' --interface 127.0.0.4 \
    -H "X-Forwarded-For: 10.9.9.$i" "http://127.0.0.1:$semap_port/api/v1/sessions")
  [ "$code" = 429 ] && break
  n=$((n + 1))
done
[ "$n" -lt 20 ] && pass || fail "an untrusted peer escaped its limit by forging X-Forwarded-For"
kill -TERM $nginx_pid $semap_pid; wait $nginx_pid $semap_pid 2>/dev/null

# Without --trusted-proxy the proxy's clients are one client.
start_semap untrusted
semap_pid=$pid
start_nginx "$port"
base="http://127.0.0.1:$proxy"
a=$(answered_before_refusal 127.0.0.2 "$base/api/v1/sessions")
code=$(status_from 127.0.0.3 "$base/api/v1/sessions")
[ "$code" = 429 ] && pass || fail "without --trusted-proxy a second client of the proxy got $code, expected 429"
kill -TERM $nginx_pid $semap_pid; wait $nginx_pid $semap_pid 2>/dev/null
finish
