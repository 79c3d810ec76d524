#!/usr/bin/env bash
# robot_impaired.sh: the robot process (telemand-robot, docs/robot_udp.md) behind the impairment
# proxy, as the FCI would see a lossy, jittery network (issue #11, "Must show": 0.3 ms delay,
# 0.2 ms jitter, 1 % loss per direction). Three network namespaces, loopback-style link-local
# addresses only, never the host's network:
#
#   ns robot: telemand-robot on 169.254.40.1, one UDP port per arm (PORT_BASE + arm index)
#      |  veth
#   ns mid:   udp_impair, one --relay per arm: 169.254.41.2:PORT -> 169.254.40.1:PORT (both ways)
#      |  veth
#   ns daemon: telemand (realtime), every slot on the robot_udp backend at 169.254.41.2
#
# Runs --seconds N, asks `telemandctl status` half-way and 2 s before the end, then stops the robot and
# the proxy and prints per arm: the robot's command success rate, longest run of consecutive
# misses and stops (telemand-robot --report JSON), the daemon's view (status and run report),
# and the proxy's counts. Root needed (ip netns). Figures are printed, not asserted.
#
# usage: tests/bench/robot_impaired.sh [--build DIR] [--seconds N] [--delay-ms D] [--jitter-ms J]
#          [--loss P] [--seed N] [--port-base P] [--proxy-priority N] [--keep]
set -euo pipefail

SRC=$(cd "$(dirname "$0")/../.." && pwd)
BUILD=$SRC/build
SECONDS_RUN=20
DELAY_MS=0.3
JITTER_MS=0.2
LOSS=0.01
SEED=1
PORT_BASE=47600  # not the robot's default 47100: a robot_end_to_end test may run beside
PROXY_PRIO=90  # above the robot (85) and the arms (80): the proxy is the wire
KEEP=0
while [ $# -gt 0 ]; do
  case "$1" in
    --build) BUILD=$(cd "$2" && pwd); shift 2 ;;
    --seconds) SECONDS_RUN=$2; shift 2 ;;
    --delay-ms) DELAY_MS=$2; shift 2 ;;
    --jitter-ms) JITTER_MS=$2; shift 2 ;;
    --loss) LOSS=$2; shift 2 ;;
    --seed) SEED=$2; shift 2 ;;
    --port-base) PORT_BASE=$2; shift 2 ;;
    --proxy-priority) PROXY_PRIO=$2; shift 2 ;;
    --keep) KEEP=1; shift ;;
    -h|--help) sed -n '2,20p' "$0"; exit 0 ;;
    *) echo "robot_impaired.sh: unknown argument '$1' (--help)" >&2; exit 2 ;;
  esac
done

fail() { echo "robot_impaired.sh: $*" >&2; exit 2; }
[ "$(id -u)" = 0 ] || fail "needs root (ip netns)"
command -v ip >/dev/null || fail "ip not found (Debian iproute2; make deps)"
TELEMAND=$BUILD/daemon/telemand
CTL=$BUILD/tools/telemandctl/telemandctl
IMPAIR=$BUILD/tools/udp_impair/udp_impair
ROBOT=${ROBOT_EXE:-$(find "$BUILD" -name telemand-robot -type f -perm -u+x 2>/dev/null | head -1)}
for x in "$TELEMAND" "$CTL" "$IMPAIR"; do [ -x "$x" ] || fail "$x not found: build first (make build)"; done
[ -n "$ROBOT" ] && [ -x "$ROBOT" ] || fail "telemand-robot not found under $BUILD (the robot process, docs/robot_udp.md)"

TAG=$$
NS_R=tmrb$TAG NS_M=tmmid$TAG NS_D=tmdm$TAG
INSTANCE=robimp$TAG
WORK=$(mktemp -d /tmp/robot_impaired.XXXXXX)
PIDS=()
cleanup() {
  for p in "${PIDS[@]}"; do kill "$p" 2>/dev/null || true; done
  for p in "${PIDS[@]}"; do wait "$p" 2>/dev/null || true; done
  for n in "$NS_R" "$NS_M" "$NS_D"; do ip netns del "$n" 2>/dev/null || true; done
  rm -f "/dev/shm/telemand.$INSTANCE" "/dev/shm/telemand.$INSTANCE.req"
  if [ "$KEEP" = 1 ]; then echo "robot_impaired.sh: outputs kept in $WORK"; else rm -rf "$WORK"; fi
}
trap cleanup EXIT

# --- network: robot -- mid -- daemon -------------------------------------------------------
ip netns add "$NS_R"; ip netns add "$NS_M"; ip netns add "$NS_D"
ip link add r$TAG netns "$NS_R" type veth peer name mr$TAG netns "$NS_M"
ip link add d$TAG netns "$NS_D" type veth peer name md$TAG netns "$NS_M"
ip -n "$NS_R" addr add 169.254.40.1/24 dev r$TAG
ip -n "$NS_M" addr add 169.254.40.2/24 dev mr$TAG
ip -n "$NS_M" addr add 169.254.41.2/24 dev md$TAG
ip -n "$NS_D" addr add 169.254.41.1/24 dev d$TAG
for n in "$NS_R" "$NS_M" "$NS_D"; do ip -n "$n" link set lo up; done
ip -n "$NS_R" link set r$TAG up; ip -n "$NS_M" link set mr$TAG up
ip -n "$NS_M" link set md$TAG up; ip -n "$NS_D" link set d$TAG up

# --- configurations --------------------------------------------------------------------------
# One file for both processes (docs/robot_udp.md "One configuration file for both processes"):
# the shipped configuration whose backend becomes the instance `sim` (the robot's simulation) and
# the instance `robot` (robot_udp at the proxy's near address), the daemon's default_backend.
ln -s "$SRC/config/urdf" "$WORK/urdf"
ln -s "$SRC/config/scenarios" "$WORK/scenarios"
python3 "$SRC/tests/bench/rt_floor.py" --write-robot-config "$SRC/config/telemand.yaml" "$WORK/robot.yaml" \
  --robot-host 169.254.41.2 --robot-port "$PORT_BASE"

# --- processes -------------------------------------------------------------------------------
ip netns exec "$NS_R" "$ROBOT" --config "$WORK/robot.yaml" --backend sim --bind 169.254.40.1 \
  --port "$PORT_BASE" --report "$WORK/robot.json" > "$WORK/robot.log" 2>&1 &
PIDS+=($!)
RELAYS=()
for i in 0 1 2 3; do
  p=$((PORT_BASE + i))
  RELAYS+=(--relay "169.254.41.2:$p=169.254.40.1:$p")
done
ip netns exec "$NS_M" "$IMPAIR" "${RELAYS[@]}" --delay-ms "$DELAY_MS" --jitter-ms "$JITTER_MS" --loss "$LOSS" \
  --seed "$SEED" --rt-priority "$PROXY_PRIO" > "$WORK/proxy.log" 2>&1 &
PROXY_PID=$!
PIDS+=($PROXY_PID)
sleep 1
echo "robot_impaired.sh: ${SECONDS_RUN} s, proxy delay ${DELAY_MS} ms + jitter ${JITTER_MS} ms, loss ${LOSS} per direction (seed ${SEED}), ports ${PORT_BASE}..$((PORT_BASE + 3)); load $(cut -d' ' -f1 /proc/loadavg)"
ip netns exec "$NS_D" "$TELEMAND" --config "$WORK/robot.yaml" --clock realtime --instance "$INSTANCE" \
  --duration "$SECONDS_RUN" --report "$WORK/daemon.json" > "$WORK/daemon.log" 2>&1 &
DAEMON_PID=$!
PIDS+=($DAEMON_PID)
half=$(python3 -c "print(max(1.0, $SECONDS_RUN / 2))")
rest=$(python3 -c "print(max(0.0, $SECONDS_RUN / 2 - 2))")
sleep "$half"
echo; echo "== telemandctl status, half-way =="
"$CTL" --instance "$INSTANCE" status 2>&1 | tee "$WORK/status_half.txt" || true
sleep "$rest"
echo; echo "== telemandctl status, 2 s before the end =="
"$CTL" --instance "$INSTANCE" status 2>&1 | tee "$WORK/status_end.txt" || true
wait "$DAEMON_PID" || echo "robot_impaired.sh: the daemon exited $? (log: $WORK/daemon.log)"
kill -TERM "${PIDS[0]}" "$PROXY_PID" 2>/dev/null || true
wait "${PIDS[0]}" 2>/dev/null || true
wait "$PROXY_PID" 2>/dev/null || true
PIDS=()

echo; echo "== proxy =="
grep '^udp_impair:' "$WORK/proxy.log" || cat "$WORK/proxy.log"
echo; echo "== per arm =="
python3 - "$WORK/robot.json" "$WORK/daemon.json" <<'EOF'
import json, sys
def load(p):
    try:
        return json.load(open(p, encoding="utf-8"))
    except (OSError, ValueError) as e:
        print(f"  {p}: {e}")
        return {}
robot, daemon = load(sys.argv[1]), load(sys.argv[2])
rarms = robot.get("arms", {})
darms = daemon.get("arms", {})
print("| arm | robot ticks | taken | missed | late | success rate | recent (100) | longest miss run | stops | "
      "daemon: state, fault latched, cycles, overruns |")
print("|---|---|---|---|---|---|---|---|---|---|")
for arm in ["operator_left", "operator_right", "avatar_left", "avatar_right"]:
    r = rarms.get(arm, {})
    d = darms.get(arm, {})
    def g(k, fmt="{}"):
        return fmt.format(r[k]) if k in r else "?"
    print(f"| {arm} | {g('ticks')} | {g('taken')} | {g('missed')} | {g('late')} | {g('success_rate', '{:.5f}')} | "
          f"{g('recent_success_rate', '{:.3f}')} | {g('longest_miss_run')} | {g('stops')} | {d.get('state', '?')}, "
          f"{d.get('fault_latched', '?')}, {d.get('cycles', '?')}, {d.get('overruns', '?')} |")
if rarms and all(a.get("taken", 0) == 0 for a in rarms.values()):
    print("robot_impaired.sh: the robot took no command at all: the daemon's arm threads did not run "
          "device-clocked (wait_arm sends the commands), so the success rate says nothing here")
EOF
