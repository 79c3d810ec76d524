#!/usr/bin/env bash
# Where the cycles' time went, with a stall injected into one stage (issue 11 "must show"; docs/
# ARCHITECTURE.md "The cycle's stages"): the shipped configuration on the realtime clock, its
# backend wrapped by fault_inject whose `slow` kind makes every read_arm of avatar_left take
# SLOW_MS of wall-clock time from 2 s for STALL_S seconds (docs/safety.md "Fault injection"). While
# the stall lasts, prints `telemandctl status` (the stage table of every arm) and the deadline_miss
# events; after the run, the report's per-stage figures of every arm.
#
#   tests/bench/stage_stall.sh [BUILD_DIR] [SLOW_MS] [STALL_S]     (defaults: build 1.5 6; STALL_S whole seconds)
#
# SLOW_MS must stay under devices.call_budget_ms (10 ms): a longer call is a device fault, not a
# slow stage. Not a ctest test (realtime, wall-clock): a command to run and read.
set -euo pipefail
src="$(cd "$(dirname "$0")/../.." && pwd)"
build="${1:-$src/build}"
slow_ms="${2:-1.5}"
stall_s="${3:-6}"
telemand="$build/daemon/telemand"
ctl="$build/tools/telemandctl/telemandctl"
for f in "$telemand" "$ctl"; do
  [[ -x "$f" ]] || { echo "stage_stall.sh: $f not built (cmake --build $build)" >&2; exit 2; }
done
dir="$(mktemp -d /tmp/telemand_stage_stall.XXXXXX)"
trap '[[ -n "${KEEP:-}" ]] || rm -rf "$dir"' EXIT
ln -s "$src/config/urdf" "$dir/urdf"
ln -s "$src/config/scenarios" "$dir/scenarios"
# The shipped configuration, its backend section replaced by fault_inject around sim_ode.
python3 - "$src/config/telemand.yaml" "$dir/telemand.yaml" "$slow_ms" "$stall_s" <<'EOF'
import re, sys
text = open(sys.argv[1]).read()
backend = ("backend:\n  plugin: fault_inject\n  options:\n    inner: sim_ode\n"
           "    inner_options: {virtual_human: {D_t_Ns_m: 120.0}, contact: {mu: 0.5}}\n"
           "    faults: [{arm: avatar_left, slot: arm, kind: slow, value: %s, start_s: 2.0, duration_s: %s}]\n\n"
           % (sys.argv[3], sys.argv[4]))
m = re.search(r"(^|\n)backend:[^\n]*\n(([ \t][^\n]*|)\n)*", text)
if not m:
    sys.exit("stage_stall.sh: no backend: section in telemand.yaml")
open(sys.argv[2], "w").write(text[:m.start()] + m.group(1) + backend + text[m.end():])
EOF
instance="stage_stall_$$"
duration=$((2 + stall_s + 4))
echo "== telemand --clock realtime --duration $duration: avatar_left read_arm takes $slow_ms ms from 2 s for $stall_s s"
"$telemand" --config "$dir/telemand.yaml" --instance "$instance" --clock realtime --duration "$duration" \
  --report "$dir/report.json" >"$dir/telemand.log" 2>&1 &
pid=$!
# The run's clock starts when the daemon runs (its segment appears); the stall starts 2 s later.
for _ in $(seq 600); do
  "$ctl" --instance "$instance" --json status 2>/dev/null | grep -q '"state":"running"' && break
  kill -0 "$pid" 2>/dev/null || break
  sleep 0.1
done
sleep $((2 + stall_s / 2))  # the middle of the stall (a loaded machine starts processes slowly)
echo "== telemandctl status (during the stall)"
"$ctl" --instance "$instance" status || true
echo "== deadline_miss events"
"$ctl" --instance "$instance" events | grep deadline_miss || echo "(none)"
echo "== other warnings and errors of avatar_left"
"$ctl" --instance "$instance" events | grep avatar_left | grep -v "deadline_miss\|  info  " || echo "(none)"
if ! wait "$pid"; then
  echo "telemand exited with an error; its log:"
  tail -20 "$dir/telemand.log"
fi
echo "== report: per-stage figures (ns) and deadline misses"
python3 - "$dir/report.json" <<'EOF'
import json, sys
r = json.load(open(sys.argv[1]))
for arm, a in r["arms"].items():
    print("%-15s deadline_misses %d  overruns %d  compute mean %.0f" % (arm, a["deadline_misses"], a["overruns"], a["compute_ns"]["mean"]))
    print("  %-8s %10s %10s %10s %10s %10s" % ("stage", "p50_ns", "p99_ns", "p999_ns", "max_ns", "mean_ns"))
    for name, s in a["stages"].items():
        print("  %-8s %10d %10d %10d %10d %10.0f" % (name, s["p50_ns"], s["p99_ns"], s["p999_ns"], s["max_ns"], s["mean_ns"]))
EOF
