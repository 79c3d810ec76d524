#!/usr/bin/env bash
# `telemandctl serve` against a running daemon (the shipped configuration in lockstep, paced at
# real time: speed_factor 1), driven by a node script using the protocol's reference client.
# usage: serve_test.sh TELEMAND TELEMANDCTL SOURCE_DIR NPM_MODULES basic|hostile
set -u
TELEMAND=$1 CTL=$2 SRC=$3 NPM=$4 MODE=$5
HERE=$(cd "$(dirname "$0")" && pwd)
fail() { echo "FAIL: $*" >&2; exit 1; }
[ -d "$NPM/@foxglove/ws-protocol" ] && [ -d "$NPM/ws" ] ||
  fail "$NPM has no @foxglove/ws-protocol or ws: run 'make npm-deps' (or 'cd tests/npm && npm ci --ignore-scripts')"
command -v node >/dev/null || fail "node is not installed (Debian package nodejs; make deps)"

INST="serve_${MODE}_$$"
TMP=$(mktemp -d /tmp/telemand_serve_test.XXXXXX)
DAEMON_PID= SERVE_PID=
cleanup() {
  [ -n "$SERVE_PID" ] && kill "$SERVE_PID" 2>/dev/null && wait "$SERVE_PID" 2>/dev/null
  [ -n "$DAEMON_PID" ] && kill "$DAEMON_PID" 2>/dev/null && wait "$DAEMON_PID" 2>/dev/null
  rm -f "/dev/shm/telemand.$INST" "/dev/shm/telemand.$INST.req"
  rm -rf "$TMP"
}
trap cleanup EXIT

# The shipped configuration, paced at real time, beside links to its scenarios and URDFs.
cp "$SRC/config/telemand.yaml" "$TMP/telemand.yaml"
ln -s "$SRC/config/scenarios" "$TMP/scenarios"
ln -s "$SRC/config/urdf" "$TMP/urdf"
grep -q '^speed_factor:' "$TMP/telemand.yaml" && fail "config/telemand.yaml sets speed_factor; adapt this test"
echo "speed_factor: 1" >>"$TMP/telemand.yaml"

"$TELEMAND" --config "$TMP/telemand.yaml" --instance "$INST" --clock lockstep --duration 0 >"$TMP/daemon.log" 2>&1 &
DAEMON_PID=$!
for _ in $(seq 300); do
  "$CTL" --instance "$INST" status >/dev/null 2>&1 && break
  kill -0 "$DAEMON_PID" 2>/dev/null || { cat "$TMP/daemon.log" >&2; fail "the daemon exited"; }
  sleep 0.1
done
"$CTL" --instance "$INST" status >/dev/null 2>&1 || { cat "$TMP/daemon.log" >&2; fail "the daemon did not start"; }

# serve on an ephemeral port; the port is in its start line.
start_serve() {
  "$CTL" --instance "$INST" serve --port 0 "$@" 2>"$TMP/serve.err" &
  SERVE_PID=$!
  PORT=
  for _ in $(seq 300); do
    PORT=$(sed -n 's/^serve: .* ws:\/\/[0-9.]*:\([0-9]*\) .*/\1/p' "$TMP/serve.err")
    [ -n "$PORT" ] && break
    kill -0 "$SERVE_PID" 2>/dev/null || { cat "$TMP/serve.err" >&2; fail "serve exited"; }
    sleep 0.1
  done
  [ -n "$PORT" ] || { cat "$TMP/serve.err" >&2; fail "serve printed no port"; }
}
stop_serve() {
  kill -TERM "$SERVE_PID"
  wait "$SERVE_PID"
  local rc=$?
  SERVE_PID=
  cat "$TMP/serve.err"
  [ "$rc" = 0 ] || fail "serve exited with $rc after SIGTERM"
}

export TELEMAND_NPM_MODULES=$NPM
case "$MODE" in
basic)
  # Usage errors: a --bind that is not an address, the port range (exit 2, the message names it).
  out=$("$CTL" --instance "$INST" serve --bind localhost 2>&1); rc=$?
  [ "$rc" = 2 ] && [[ "$out" == *"--bind expects a numeric IPv4 or IPv6 address"* ]] || fail "--bind localhost: rc $rc: $out"
  out=$("$CTL" --instance "$INST" serve --port 70000 2>&1); rc=$?
  [ "$rc" = 2 ] && [[ "$out" == *"--port"* ]] || fail "--port 70000: rc $rc: $out"
  # Beyond loopback: the warning, then a client still connects through 127.0.0.1.
  start_serve --bind 0.0.0.0
  grep -q "^serving UNAUTHENTICATED telemetry on 0.0.0.0:$PORT (anyone who can reach it can read it)$" "$TMP/serve.err" ||
    { cat "$TMP/serve.err" >&2; fail "no unauthenticated warning for --bind 0.0.0.0"; }
  stop_serve >/dev/null
  start_serve
  grep -q UNAUTHENTICATED "$TMP/serve.err" && fail "the unauthenticated warning on loopback"
  # A second serve on the same port: exit 1 naming the address.
  out=$("$CTL" --instance "$INST" serve --port "$PORT" 2>&1); rc=$?
  [ "$rc" = 1 ] && [[ "$out" == *"serve: cannot listen on 127.0.0.1:$PORT (address in use or not available?)"* ]] ||
    fail "second serve on port $PORT: rc $rc: $out"
  node "$HERE/serve_client_test.js" "ws://127.0.0.1:$PORT" 2000 || { cat "$TMP/serve.err" >&2; fail "client test"; }
  stop_serve
  # The JSON encoding (JSON schema + JSON messages) through the same checks.
  start_serve --encoding json
  node "$HERE/serve_client_test.js" "ws://127.0.0.1:$PORT" 500 || { cat "$TMP/serve.err" >&2; fail "client test (json)"; }
  stop_serve
  # The daemon stops while serve runs: serve ends by itself (exit 0) and says why.
  start_serve
  kill -TERM "$DAEMON_PID"; wait "$DAEMON_PID"; DAEMON_PID=
  wait "$SERVE_PID"; rc=$?; SERVE_PID=
  grep -q "^serve: daemon pid [0-9]* of instance '$INST' went away$" "$TMP/serve.err" && [ "$rc" = 0 ] ||
    { cat "$TMP/serve.err" >&2; fail "serve after the daemon stopped: rc $rc"; }
  echo "PASS (basic)"
  exit 0
  ;;
hostile)
  # Small queues (256 KiB, 512 messages) so that the client that never reads fills its queue soon.
  start_serve --queue-kib 256 --queue-messages 512
  node "$HERE/serve_hostile_test.js" "ws://127.0.0.1:$PORT" "$SERVE_PID" 262144 || { cat "$TMP/serve.err" >&2; fail "hostile test"; }
  err=$(stop_serve)
  echo "$err"
  # The client that never read: its drops are counted.
  echo "$err" | grep -Eq "client [0-9]+ \(.*\) closed: sent [0-9]+ messages, dropped [1-9][0-9]* messages" ||
    fail "no client with dropped messages counted"
  ;;
*) fail "mode $MODE" ;;
esac
kill -0 "$DAEMON_PID" 2>/dev/null || fail "the daemon died during the test"
echo "PASS ($MODE)"
