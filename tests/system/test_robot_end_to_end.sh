#!/usr/bin/env bash
# END TO END over the robot process (docs/robot_udp.md): telemand-robot serves the four arms of
# the shipped configuration's simulation over loopback UDP; the daemon runs them through the
# robot_udp backend (device-clocked, realtime clock).
#
#   tests/system/test_robot_end_to_end.sh BUILD_DIR [OUT_DIR]
#
# 1. One configuration for both processes, made from config/telemand.yaml: `backend:` becomes
#    `backends: {sim: <the former section>, robot: robot_udp}`, default_backend robot.
# 2. Robot and daemon start; every arm must reach `tracking` (status --json).
#    (devices.clock_watchdog_ms 300 and --max-misses 1000: bounds for a noisy shared machine.)
# 3. The robot prints its counters (SIGUSR1); per arm taken + missed + stopped_ticks = ticks -
#    first_command_tick, and success_rate = taken / (taken + missed) (the doc's rules).
# 4. SIGKILL of the robot: each arm must report a fault event (the daemon's device-clock watchdog;
#    without it in this build the part is skipped, said on stdout).
# 5. Robot restarted, `telemandctl recover all`: every arm back to tracking.
# 6. Daemon and robot end; the robot's --report JSON is checked as in 3.
# No assertion on timing: every wait is a bound for a loaded machine, not a measurement.
set -euo pipefail

BUILD=$(cd "${1:?usage: $0 BUILD_DIR [OUT_DIR]}" && pwd)
OUT=${2:-$(mktemp -d /tmp/robot_e2e.XXXXXX)}
rm -rf "$OUT"
mkdir -p "$OUT"
SRC=$(cd "$(dirname "$0")/../.." && pwd)
DAEMON=$BUILD/daemon/telemand
CTL=$BUILD/tools/telemandctl/telemandctl
ROBOT=$BUILD/tools/robot/telemand-robot
for b in "$DAEMON" "$CTL" "$ROBOT"; do [[ -x $b ]] || { echo "missing $b (build first)"; exit 1; }; done
INST=robot_e2e_$$
# Four consecutive free UDP ports.
PORT=$(python3 - <<'PY'
import socket, random
for _ in range(200):
    base = random.randint(20000, 60000)
    socks = []
    try:
        for i in range(4):
            s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM); s.bind(("127.0.0.1", base + i)); socks.append(s)
        print(base); break
    except OSError:
        pass
    finally:
        for s in socks: s.close()
PY
)

cp -r "$SRC/config/urdf" "$SRC/config/scenarios" "$OUT/"
python3 - "$SRC/config/telemand.yaml" "$OUT/robot.yaml" "$PORT" <<'EOF2'
import sys
src, dst, port = sys.argv[1], sys.argv[2], sys.argv[3]
lines = open(src).read().split("\n")
out, i = [], 0
while i < len(lines):
    line = lines[i]
    if line.startswith("backend:"):
        out.append("backends:")
        out.append("  sim:")
        i += 1
        while i < len(lines) and (lines[i].startswith(" ") or lines[i] == ""):
            out.append("  " + lines[i] if lines[i] else "")
            i += 1
        out.append("  robot:")
        out.append("    plugin: robot_udp")
        out.append("    options: {host: 127.0.0.1, base_port: %s, connect_timeout_ms: 20000, recover_timeout_ms: 5000}" % port)
        out.append("default_backend: robot")
        continue
    out.append(line)
    i += 1
# A watchdog for a noisy shared VM (a bound, not a measurement): the default 10 ms trips on a
# scheduling stall of the test machine before any kill.
out.append("devices: {clock_watchdog_ms: 300}")
open(dst, "w").write("\n".join(out))
EOF2

RPID=""
DPID=""
cleanup() {
  [[ -n $DPID ]] && kill "$DPID" 2>/dev/null || true
  [[ -n $RPID ]] && kill "$RPID" 2>/dev/null || true
  wait 2>/dev/null || true
}
trap cleanup EXIT

start_robot() {  # start_robot LOGNAME
  "$ROBOT" --config "$OUT/robot.yaml" --backend sim --port "$PORT" --max-misses 1000 --report "$OUT/$1.json" >"$OUT/$1.log" 2>&1 &
  RPID=$!
  for _ in $(seq 400); do grep -q "serving" "$OUT/$1.log" 2>/dev/null && return 0; sleep 0.05; done
  echo "FAIL: the robot did not start"; cat "$OUT/$1.log"; exit 1
}

# Every arm in state $1 (status --json), within a bound of $2 s.
wait_state() {
  local want=$1 bound=$2
  local until=$((SECONDS + bound))
  while ((SECONDS < until)); do
    if "$CTL" --instance "$INST" --json status >"$OUT/status.json" 2>/dev/null &&
      python3 - "$OUT/status.json" "$want" <<'PY'
import json, sys
s = json.load(open(sys.argv[1]))
arms = s.get("arms") or []
sys.exit(0 if len(arms) == 4 and all(a["state"] == sys.argv[2] for a in arms) else 1)
PY
    then return 0; fi
    sleep 0.1
  done
  echo "FAIL: not every arm reached $want within ${bound} s:"; python3 -c "
import json; s=json.load(open('$OUT/status.json')); print([(a['name'], a['state']) for a in s.get('arms') or []])" || true
  return 1
}

# The counters' consistency (docs/robot_udp.md "Exchange rules" 6) from a JSON report.
check_counters() {  # check_counters FILE
  python3 - "$1" <<'PY'
import json, sys
r = json.load(open(sys.argv[1]))["arms"]
assert len(r) == 4, r
for name, c in r.items():
    counted = c["taken"] + c["missed"] + c["stopped_ticks"]
    assert c["first_command_tick"] >= 0, (name, c)
    assert counted == c["ticks"] - c["first_command_tick"] - c["idle_ticks_after_recover"], (name, c)
    assert c["taken"] > 0, (name, c)
    n = c["taken"] + c["missed"]
    assert abs(c["success_rate"] - c["taken"] / n) < 1e-8, (name, c)  # the report prints 9 significant digits
    assert c["longest_miss_run"] <= c["missed"], (name, c)
    print("%-15s ticks %d first %d taken %d missed %d late %d longest %d stops %d success %.6f" % (
        name, c["ticks"], c["first_command_tick"], c["taken"], c["missed"], c["late"], c["longest_miss_run"],
        c["stops"], c["success_rate"]))
PY
}

start_robot robot1
# Its tick runs below the daemon's arm threads (the shipped arms are at SCHED_FIFO 80: 80 - 5).
grep -q "tick priority 75)" "$OUT/robot1.log" ||
  { echo "FAIL: the robot's tick priority is not 75 (the arms' 80 - 5):"; cat "$OUT/robot1.log"; exit 1; }
"$DAEMON" --config "$OUT/robot.yaml" --clock realtime --duration 600 --instance "$INST" \
  --scenario "$OUT/scenarios/demo.yaml" --report "$OUT/daemon.json" >"$OUT/daemon.log" 2>&1 &
DPID=$!
# Up once it says "running instance" (after its backends were created and activated).
for _ in $(seq 1200); do grep -q "running instance" "$OUT/daemon.log" && break; kill -0 $DPID 2>/dev/null || break; sleep 0.05; done
kill -0 $DPID 2>/dev/null || { echo "FAIL: the daemon did not start"; cat "$OUT/daemon.log" "$OUT/robot1.log"; exit 1; }
grep -q "backend instance 'sim' serves no slot: not created" "$OUT/daemon.log" ||
  { echo "FAIL: no 'serves no slot' line in the daemon's log"; cat "$OUT/daemon.log"; exit 1; }
wait_state tracking 60
echo "every arm tracking over the robot process"
sleep 2
kill -USR1 "$RPID"
sleep 0.5
grep "telemand-robot: .*: ticks" "$OUT/robot1.log" | tail -4

# Kill the robot: the daemon's device-clock watchdog must fault every arm.
kill -9 "$RPID"
wait "$RPID" 2>/dev/null || true
RPID=""
if grep -q "clock_watchdog_ms" "$DAEMON"; then
  if ! wait_state fault 30; then exit 1; fi
  "$CTL" --instance "$INST" events >"$OUT/events.txt" 2>/dev/null || true
  for arm in operator_left operator_right avatar_left avatar_right; do
    grep -E "^ *[0-9.]+ +$arm .*(no state from the device|fault)" "$OUT/events.txt" >/dev/null ||
      { echo "FAIL: no fault event for $arm"; cat "$OUT/events.txt"; exit 1; }
  done
  echo "every arm faulted after the robot was killed"
  start_robot robot2
  "$CTL" --instance "$INST" recover all --timeout 60 >"$OUT/recover.txt" 2>&1 ||
    { echo "FAIL: recover all"; cat "$OUT/recover.txt"; exit 1; }
  wait_state tracking 60
  echo "every arm tracking again after recover all"
else
  echo "SKIPPED (this daemon has no device-clock watchdog): fault and recover after the robot's SIGKILL"
  start_robot robot2
fi
sleep 2
kill -TERM "$DPID"
DRC=0
wait "$DPID" || DRC=$?
DPID=""
echo "daemon exit code $DRC (1 after a latched fault: docs/telemandctl.md)"
[[ $DRC -le 1 ]] || { echo "FAIL: the daemon's exit status"; tail -20 "$OUT/daemon.log"; exit 1; }
kill -TERM "$RPID"
wait "$RPID" || true
RPID=""
grep "robot_udp\[" "$OUT/daemon.log" || true
check_counters "$OUT/robot2.json"
echo "PASS"
