#!/usr/bin/env bash
# The issue-16 measurement of `telemandctl serve`: the realtime daemon (shipped configuration,
# 1 kHz arm threads) with serve attached, in one run three phases of WINDOW_S seconds each with
# 0, 1 and 4 reference clients (@foxglove/ws-protocol, tests/bench/serve_rate_client.js)
# subscribed to the four sample channels. Per phase: each client's rate per sample channel
# (messages / wall seconds; the goal 1,000 +- 10 Hz) and the cycles it spanned, and the daemon's
# wake-up and compute p99 per arm from the samples' own wake_latency_ns / compute_ns, read by a
# `telemandctl record --format mcap` that runs in every phase alike (decoded afterwards by
# serve_rate_p99.js with @mcap/core).
# usage: tests/bench/serve_rate.sh [BUILD_DIR] [WINDOW_S]     (defaults: build, 30)
set -u
SRC=$(cd "$(dirname "$0")/../.." && pwd)
BUILD=$(cd "${1:-$SRC/build}" && pwd)
WINDOW=${2:-30}
TELEMAND=$BUILD/daemon/telemand
CTL=$BUILD/tools/telemandctl/telemandctl
export TELEMAND_NPM_MODULES=$SRC/tests/npm/node_modules
fail() { echo "serve_rate: $*" >&2; exit 1; }
[ -x "$TELEMAND" ] && [ -x "$CTL" ] || fail "build first (no $TELEMAND or $CTL)"
[ -d "$TELEMAND_NPM_MODULES/@foxglove/ws-protocol" ] || fail "run make npm-deps first"

INST="serve_rate_$$"
TMP=$(mktemp -d /tmp/telemand_serve_rate.XXXXXX)
PIDS=()
cleanup() {
  for p in "${PIDS[@]}"; do kill "$p" 2>/dev/null; done
  wait 2>/dev/null
  rm -f "/dev/shm/telemand.$INST" "/dev/shm/telemand.$INST.req"
  rm -rf "$TMP"
}
trap cleanup EXIT

cp "$SRC/config/telemand.yaml" "$TMP/telemand.yaml"
ln -s "$SRC/config/scenarios" "$TMP/scenarios"
ln -s "$SRC/config/urdf" "$TMP/urdf"
"$TELEMAND" --config "$TMP/telemand.yaml" --instance "$INST" --duration 0 >"$TMP/daemon.log" 2>&1 &
PIDS+=($!)
for _ in $(seq 100); do "$CTL" --instance "$INST" status >/dev/null 2>&1 && break; sleep 0.1; done
"$CTL" --instance "$INST" status >/dev/null 2>&1 || { cat "$TMP/daemon.log"; fail "daemon did not start"; }
"$CTL" --instance "$INST" serve --port 0 2>"$TMP/serve.err" &
PIDS+=($!)
PORT=
for _ in $(seq 100); do
  PORT=$(sed -n 's/^serve: .* ws:\/\/[0-9.]*:\([0-9]*\) .*/\1/p' "$TMP/serve.err")
  [ -n "$PORT" ] && break
  sleep 0.1
done
[ -n "$PORT" ] || { cat "$TMP/serve.err"; fail "serve did not start"; }
sleep 2  # settle

echo "serve_rate: realtime daemon, serve on ws://127.0.0.1:$PORT, $WINDOW s per phase, $(nproc) CPUs"
printf "%-8s %-16s %10s %12s %14s %16s\n" phase arm records "wake p99 us" "compute p99 us" "client rates Hz"
for n in 0 1 4; do
  CLIENTS=()
  for i in $(seq "$n"); do
    node "$SRC/tests/bench/serve_rate_client.js" "ws://127.0.0.1:$PORT" "$WINDOW" "c$i" >"$TMP/client_${n}_${i}.json" 2>&1 &
    CLIENTS+=($!)
  done
  sleep 1.5  # the clients' own one-second warm-up, so the record window and theirs coincide
  "$CTL" --instance "$INST" record --format mcap --out "$TMP/phase_$n.mcap" --duration "$WINDOW" \
    --rings sample.operator_left,sample.operator_right,sample.avatar_left,sample.avatar_right 2>"$TMP/record_$n.err"
  for p in "${CLIENTS[@]}"; do wait "$p"; done
  rates=""
  for i in $(seq "$n"); do
    rates+=$(node -e '
      const o = JSON.parse(require("fs").readFileSync(process.argv[1], "utf8").trim().split("\n").pop());
      process.stdout.write(Object.entries(o.channels).map(([t, c]) =>
        `${t.split("/").pop()} ${c.rate_hz.toFixed(1)} (${c.messages}/${c.cycles_spanned} cycles)`).join(", "));
    ' "$TMP/client_${n}_${i}.json" 2>/dev/null || cat "$TMP/client_${n}_${i}.json")
    rates+="; "
  done
  node "$SRC/tests/bench/serve_rate_p99.js" "$TMP/phase_$n.mcap" >"$TMP/p99_$n.txt" || fail "reading $TMP/phase_$n.mcap"
  first=1
  while read -r arm records wake compute; do
    printf "%-8s %-16s %10s %12s %14s   %s\n" "$n" "$arm" "$records" "$wake" "$compute" "$([ "$first" = 1 ] && echo "${rates:--}")"
    first=0
  done <"$TMP/p99_$n.txt"
  grep -h "recorded" "$TMP/record_$n.err" | sed 's/^/         record: /'
done
"$CTL" --instance "$INST" status | grep -E "wake-up|compute|overruns" | sed 's/^/status: /'
kill "${PIDS[1]}" 2>/dev/null; wait "${PIDS[1]}" 2>/dev/null
grep -E "closed|stopped" "$TMP/serve.err" | sed 's/^/serve: /'
