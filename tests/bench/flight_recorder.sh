#!/usr/bin/env bash
# The flight recorder's cost on the 1 kHz path (issue 16 item 3 "must show"; docs/recording.md
# "Flight recorder"): the shipped configuration on the realtime clock, run ROUNDS times alternately
# with flight_recorder.enabled false and true (30 s window, a temporary directory), SECONDS each,
# one run report per run (`telemand --report`, docs/report.md). Prints per run and arm the wake-up
# p99 and compute p99 from the report (arms.<arm>.wake_latency_ns.p99, compute_ns.p99), then per
# arm the medians over the runs of each kind and the ratios on/off. Each run with the recorder on
# also sends one `telemandctl dump` half way through (a write while the arms run).
#
#   tests/bench/flight_recorder.sh [BUILD_DIR] [SECONDS] [ROUNDS]     (defaults: build 30 3)
#
# Not a ctest test (realtime, wall clock): `make bench` runs it; a short check:
#   tests/bench/flight_recorder.sh build 4 1
set -euo pipefail
src="$(cd "$(dirname "$0")/../.." && pwd)"
build="${1:-$src/build}"
seconds="${2:-30}"
rounds="${3:-3}"
telemand="$build/daemon/telemand"
ctl="$build/tools/telemandctl/telemandctl"
for f in "$telemand" "$ctl"; do
  [[ -x "$f" ]] || { echo "flight_recorder.sh: $f not built (cmake --build $build)" >&2; exit 2; }
done
dir="$(mktemp -d /tmp/telemand_flight_bench.XXXXXX)"
trap '[[ -n "${KEEP:-}" ]] || rm -rf "$dir"' EXIT
ln -s "$src/config/urdf" "$dir/urdf"
ln -s "$src/config/scenarios" "$dir/scenarios"
mkdir -p "$dir/flight"
for mode in off on; do
  enabled=false
  [[ "$mode" == on ]] && enabled=true
  { cat "$src/config/telemand.yaml"
    printf '\nflight_recorder:\n  enabled: %s\n  directory: %s\n' "$enabled" "$dir/flight"; } >"$dir/telemand_$mode.yaml"
done

for round in $(seq "$rounds"); do
  for mode in off on; do
    instance="flight_bench_${mode}_$$"
    report="$dir/report_${mode}_$round.json"
    "$telemand" --config "$dir/telemand_$mode.yaml" --instance "$instance" --clock realtime \
      --duration "$seconds" --report "$report" >"$dir/telemand_${mode}_$round.log" 2>&1 &
    pid=$!
    if [[ "$mode" == on ]]; then
      sleep "$(python3 -c "print($seconds / 2)")"
      "$ctl" --instance "$instance" dump --timeout "$seconds" | sed "s/^/round $round dump: /" || true
    fi
    wait "$pid" || echo "round $round $mode: telemand exited $? (log $dir/telemand_${mode}_$round.log)" >&2
    grep -h "flight recorder" "$dir/telemand_${mode}_$round.log" | sed "s/^/round $round: /" || true
  done
done

python3 - "$dir" "$rounds" <<'PY'
import json, statistics, sys
d, rounds = sys.argv[1], int(sys.argv[2])
fig = {}  # (mode, arm) -> {"wake": [...], "compute": [...]}
print(f"{'round':>5} {'recorder':>8} {'arm':<16} {'wake p99 us':>12} {'compute p99 us':>15}")
for r in range(1, rounds + 1):
    for mode in ("off", "on"):
        try:
            rep = json.load(open(f"{d}/report_{mode}_{r}.json"))
        except (OSError, ValueError) as e:
            print(f"round {r} {mode}: no report ({e})")
            continue
        for arm, a in sorted(rep.get("arms", {}).items()):
            w = a["wake_latency_ns"]["p99"] / 1e3
            c = a["compute_ns"]["p99"] / 1e3
            f = fig.setdefault((mode, arm), {"wake": [], "compute": []})
            f["wake"].append(w)
            f["compute"].append(c)
            print(f"{r:>5} {mode:>8} {arm:<16} {w:>12.1f} {c:>15.1f}")
print()
print(f"{'arm':<16} {'wake p99 off/on us':>20} {'ratio':>7} {'compute p99 off/on us':>23} {'ratio':>7}   (medians over rounds)")
for arm in sorted({a for (_, a) in fig}):
    off, on = fig.get(("off", arm)), fig.get(("on", arm))
    if not off or not on:
        continue
    wo, wn = statistics.median(off["wake"]), statistics.median(on["wake"])
    co, cn = statistics.median(off["compute"]), statistics.median(on["compute"])
    print(f"{arm:<16} {wo:>9.1f} / {wn:<8.1f} {wn / wo if wo else float('nan'):>7.3f} "
          f"{co:>11.1f} / {cn:<9.1f} {cn / co if co else float('nan'):>7.3f}")
PY
