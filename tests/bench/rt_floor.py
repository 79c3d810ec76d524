#!/usr/bin/env python3
"""rt_floor: the daemon's arm-thread wake-up latency against the machine's floor (cyclictest).

One run alternates cyclictest and the daemon (issue #11 item 4, docs/BENCHMARKS.md "Wake-up
latency against cyclictest"):

    cyclictest | daemon timer-clocked | [daemon device-clocked] | cyclictest | ... | cyclictest

--rounds R gives R daemon runs of each configuration and R + 1 cyclictest runs, so every daemon
run has a cyclictest run before and after it. cyclictest mirrors the daemon's realtime threads:
one single-thread cyclictest process per daemon thread (the simulation thread and the four arm
threads), at that thread's SCHED_FIFO priority and phase within the period (--secaligned=PHASE:
a common full-second origin, so the relative phases are the daemon's), at the daemon's period
(-i), memory locked (-m), clock_nanosleep(TIMER_ABSTIME) on CLOCK_MONOTONIC (cyclictest's
default, as rt::PeriodicThread), unpinned (the same floor for every placement variant).
Configurations with the same priorities and phases share their cyclictest runs (per round:
cyclictest, then their daemon runs). Each arm thread is compared with its cyclictest twin (same
priority, same phase) from the cyclictest run just before its daemon run and the next one.

Quantiles are taken the way the daemon takes them (rt::LatencyHistogram::quantile_ns): the sample
of rank ceil(q * n), reported as the upper edge of its bucket in the daemon's bucket scheme (1 µs
buckets below 1024 µs, then 8 per octave). cyclictest's 1 µs histogram is re-bucketed to that
scheme, so both sides have the same resolution. A quantile whose rank falls in cyclictest's
histogram overflow (>= --histogram-us) is reported as cyclictest's max, marked '>'.

Python 3 standard library only. Needs cyclictest (Debian rt-tests) and root (or CAP_SYS_NICE,
CAP_IPC_LOCK) for SCHED_FIFO. Figures are printed, never asserted.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import re
import shutil
import signal
import statistics
import subprocess
import sys
import tempfile
import time

ARMS = ["operator_left", "operator_right", "avatar_left", "avatar_right"]
QUANTILES = [("p50", 0.5, "median"), ("p99", 0.99, "p99"), ("p99.9", 0.999, "p999"), ("max", None, "max")]
GOALS = {"p99": 1.1, "max": 1.2}

# ------------------------------------------------------------------------------------------------
# The daemon's histogram (rt/src/periodic.cpp LatencyHistogram): buckets 0..1023 are [b, b+1) µs;
# then octave o = 0..15 covers [1024 * 2^o, 2048 * 2^o) µs in 8 sub-buckets of 128 * 2^o µs; the
# last bucket is open above.
K_LINEAR = 1024
K_SUB = 8
K_BUCKETS = 1024 + 8 * 16


def slurp(path: str) -> str:
    with open(path, encoding="utf-8") as f:
        return f.read()


def daemon_bucket(us: int) -> int:
    if us < K_LINEAR:
        return us
    octave = us.bit_length() - 1 - 10
    sub = (us >> (octave + 7)) - K_SUB
    return min(K_LINEAR + K_SUB * octave + sub, K_BUCKETS - 1)


def daemon_bucket_lower_us(b: int) -> int:
    if b < K_LINEAR:
        return b
    octave, sub = divmod(b - K_LINEAR, K_SUB)
    return (128 << octave) * (K_SUB + sub)


def daemon_bucket_upper_us(b: int) -> int | None:
    """Upper edge of bucket b in µs; None for the last (open) bucket."""
    if b >= K_BUCKETS - 1:
        return None
    return daemon_bucket_lower_us(b + 1)


# ------------------------------------------------------------------------------------------------
# cyclictest -h output


class CtThread:
    """One cyclictest thread's histogram: counts per µs, overflows (>= the histogram size), max."""

    def __init__(self) -> None:
        self.hist: dict[int, int] = {}
        self.overflow = 0
        self.max_us = 0
        self.total = 0

    def merged(self, other: "CtThread") -> "CtThread":
        m = CtThread()
        for h in (self.hist, other.hist):
            for k, v in h.items():
                m.hist[k] = m.hist.get(k, 0) + v
        m.overflow = self.overflow + other.overflow
        m.max_us = max(self.max_us, other.max_us)
        m.total = self.total + other.total
        return m


def parse_cyclictest(text: str) -> list[CtThread]:
    """Parses `cyclictest -q -h US` stdout: the histogram rows "BUCKET COUNT COUNT ..." (one column
    per thread), "# Total:", "# Max Latencies:" and "# Histogram Overflows:". Raises ValueError
    naming the line when the text is not that."""
    threads: list[CtThread] = []
    seen_hist = False
    summary: dict[str, list[int]] = {}
    for lineno, raw in enumerate(text.splitlines(), 1):
        line = raw.strip()
        if not line:
            continue
        if line.startswith("#"):
            m = re.match(r"#\s*(Total|Min Latencies|Avg Latencies|Max Latencies|Histogram Overflows):\s*(.*)$", line)
            if m:
                summary[m.group(1)] = [int(x) for x in m.group(2).split()]
            continue
        fields = line.split()
        if not all(f.isdigit() for f in fields) or len(fields) < 2:
            continue  # cyclictest's warnings ("WARN: ...") and other chatter
        if not threads:
            threads = [CtThread() for _ in fields[1:]]
        if len(fields) - 1 != len(threads):
            raise ValueError(f"cyclictest output line {lineno}: expected {len(threads)} thread columns, "
                             f"found {len(fields) - 1}: {raw!r}")
        seen_hist = True
        bucket = int(fields[0])
        for t, f in zip(threads, fields[1:]):
            c = int(f)
            if c:
                t.hist[bucket] = t.hist.get(bucket, 0) + c
    if not seen_hist:
        raise ValueError("cyclictest output: expected histogram rows (cyclictest -h), found none")
    for key in ("Max Latencies", "Histogram Overflows"):
        if key not in summary:
            raise ValueError(f"cyclictest output: expected a '# {key}:' line, found none")
        if len(summary[key]) != len(threads):
            raise ValueError(f"cyclictest output: '# {key}:' has {len(summary[key])} values, "
                             f"expected one per thread ({len(threads)})")
    for i, t in enumerate(threads):
        t.max_us = summary["Max Latencies"][i]
        t.overflow = summary["Histogram Overflows"][i]
        t.total = sum(t.hist.values()) + t.overflow
    return threads


def pooled(threads: list[CtThread]) -> CtThread:
    out = CtThread()
    for t in threads:
        out = out.merged(t)
    return out


def ct_quantile_us(t: CtThread, q: float | None) -> tuple[float, bool]:
    """(value in µs, is_lower_bound). q None: the max. As rt::LatencyHistogram::quantile_ns: the
    sample of rank ceil(q n) (at least 1), the upper edge of its daemon bucket (the max when that
    is the open last bucket)."""
    if q is None:
        return float(t.max_us), False
    n = t.total
    if n == 0:
        return 0.0, False
    rank = min(max(math.ceil(q * n), 1), n)
    # Re-bucket to the daemon's scheme.
    counts: dict[int, int] = {}
    for us, c in t.hist.items():
        b = daemon_bucket(us)
        counts[b] = counts.get(b, 0) + c
    cum = 0
    for b in sorted(counts):
        cum += counts[b]
        if cum >= rank:
            up = daemon_bucket_upper_us(b)
            return (float(t.max_us) if up is None else float(up)), False
    return float(t.max_us), True  # in the overflow: cyclictest's max bounds it


# ------------------------------------------------------------------------------------------------
# The daemon's run report (docs/report.md): arms.<arm>.wake_latency_ns.{median,p99,p999,max}


def parse_report(text: str, source: str = "report") -> dict[str, dict[str, float]]:
    try:
        rep = json.loads(text)
    except json.JSONDecodeError as e:
        raise ValueError(f"{source}:{e.lineno}:{e.colno}: expected the run report's JSON, {e.msg}") from e
    arms = rep.get("arms")
    if not isinstance(arms, dict) or not arms:
        raise ValueError(f"{source}: expected key 'arms' with at least one arm, found {arms!r}")
    out: dict[str, dict[str, float]] = {}
    for name, a in arms.items():
        w = a.get("wake_latency_ns") if isinstance(a, dict) else None
        if not isinstance(w, dict):
            raise ValueError(f"{source}: arms.{name}.wake_latency_ns: expected an object, found {w!r}")
        row: dict[str, float] = {}
        for label, _, key in QUANTILES:
            if not isinstance(w.get(key), (int, float)):
                raise ValueError(f"{source}: arms.{name}.wake_latency_ns.{key}: expected a number, found {w.get(key)!r}")
            row[label] = w[key] / 1000.0
        row["cycles"] = a.get("cycles", 0)
        row["overruns"] = a.get("overruns", 0)
        row["sched_fifo"] = a.get("sched_fifo", False)
        out[name] = row
    return out


def fmt_us(v: float, lower_bound: bool = False) -> str:
    s = f"{v:.0f}" if v >= 100 else f"{v:.1f}"
    return (">" if lower_bound else "") + s


def ratio_rows(daemon: dict[str, dict[str, float]], floor_by_arm: dict[str, CtThread]) -> list[dict]:
    """One row per arm: the daemon's quantiles, cyclictest's (pooled floor of the arm's priority
    group) and their ratios."""
    rows = []
    for arm in ARMS:
        if arm not in daemon:
            continue
        ct = floor_by_arm[arm]
        row = {"arm": arm, "daemon_us": {}, "cyclictest_us": {}, "ratio": {}, "ct_bound": {}}
        for label, q, _ in QUANTILES:
            d = daemon[arm][label]
            c, bound = ct_quantile_us(ct, q)
            row["daemon_us"][label] = d
            row["cyclictest_us"][label] = c
            row["ct_bound"][label] = bound
            row["ratio"][label] = d / c if c > 0 else float("inf")
        row["cycles"] = daemon[arm]["cycles"]
        row["overruns"] = daemon[arm]["overruns"]
        rows.append(row)
    return rows


def print_table(title: str, rows: list[dict], out=sys.stdout) -> None:
    print(f"\n{title}", file=out)
    hdr = "| arm thread | " + " | ".join(f"{l} µs (ct) ratio" for l, _, _ in QUANTILES) + " | overruns |"
    print(hdr, file=out)
    print("|---" * (len(QUANTILES) + 2) + "|", file=out)
    for r in rows:
        cells = []
        for label, _, _ in QUANTILES:
            cells.append(f"{fmt_us(r['daemon_us'][label])} ({fmt_us(r['cyclictest_us'][label], r['ct_bound'][label])}) "
                         f"{r['ratio'][label]:.2f}")
        print(f"| {r['arm']} | " + " | ".join(cells) + f" | {r['overruns']} |", file=out)


def summarize(rounds: list[list[dict]], out=sys.stdout) -> dict:
    """Median and worst of the per-round ratios, per arm and quantile, with the goals."""
    summary: dict = {}
    print("\nSummary over rounds: ratio daemon / cyclictest, median [worst] of the rounds; "
          f"goals p99 <= {GOALS['p99']}, max <= {GOALS['max']}", file=out)
    print("| arm thread | " + " | ".join(l for l, _, _ in QUANTILES) + " | goals |", file=out)
    print("|---" * (len(QUANTILES) + 2) + "|", file=out)
    for arm in ARMS:
        per = [r for rows in rounds for r in rows if r["arm"] == arm]
        if not per:
            continue
        summary[arm] = {}
        cells = []
        verdicts = []
        for label, _, _ in QUANTILES:
            vals = [r["ratio"][label] for r in per]
            med, worst = statistics.median(vals), max(vals)
            summary[arm][label] = {"median": med, "worst": worst}
            cells.append(f"{med:.2f} [{worst:.2f}]")
            if label in GOALS:
                verdicts.append(f"{label} {'ok' if med <= GOALS[label] else 'MISS'}")
        print(f"| {arm} | " + " | ".join(cells) + " | " + ", ".join(verdicts) + " |", file=out)
    return summary


# ------------------------------------------------------------------------------------------------
# Configurations: the shipped one, or a variant of its realtime settings written to a copy of the
# config directory (paths in the config are relative to its directory).

DEFAULT_SIM = {"priority": 85, "cpu": -1, "phase_us": 0}


def default_arm_rt(i: int, period_us: float) -> dict:
    # daemon/src/config.cpp: priority 80, no affinity, phase = period * (i + 1) / 5.
    return {"priority": 80, "cpu": -1, "phase_us": period_us * (i + 1) / 5}


def flow_map(text: str) -> dict:
    out = {}
    for part in text.strip().strip("{}").split(","):
        if ":" in part:
            k, v = part.split(":", 1)
            v = v.split("#")[0].strip()
            out[k.strip()] = float(v) if "." in v else int(v)
    return out


def read_rt_settings(config_text: str) -> tuple[float, dict, dict[str, dict]]:
    """(period_us, sim rt, arm rt by name) from the config's realtime.sim and arms.<arm>.rt flow
    maps (the form this file writes and config/telemand.yaml uses), code defaults elsewhere."""
    period_us = 1000.0
    m = re.search(r"^realtime:\s*\n((?:[ ]+.*\n?)*)", config_text, re.M)
    sim = dict(DEFAULT_SIM)
    if m:
        block = m.group(1)
        p = re.search(r"^\s+period_us:\s*([0-9.]+)", block, re.M)
        if p:
            period_us = float(p.group(1))
        s = re.search(r"^\s+sim:\s*(\{.*\})", block, re.M)
        if s:
            sim.update(flow_map(s.group(1)))
    arms = {}
    for i, arm in enumerate(ARMS):
        rt = default_arm_rt(i, period_us)
        a = re.search(rf"^  {arm}:\s*\n((?:    .*\n?)*)", config_text, re.M)
        if a:
            r = re.search(r"^    rt:\s*(\{.*\})", a.group(1), re.M)
            if r:
                rt.update(flow_map(r.group(1)))
        arms[arm] = rt
    return period_us, sim, arms


def fm(d: dict) -> str:
    return "{" + ", ".join(f"{k}: {v}" for k, v in d.items()) + "}"


def write_variant(config_path: str, tmpdir: str, name: str, sim: dict | None, arms: dict[str, dict] | None,
                  lock_memory: bool | None) -> str:
    """Copies the config's directory to tmpdir/name and rewrites its realtime settings there."""
    src_dir = os.path.dirname(os.path.abspath(config_path))
    dst_dir = os.path.join(tmpdir, name)
    shutil.copytree(src_dir, dst_dir)
    path = os.path.join(dst_dir, os.path.basename(config_path))
    text = slurp(path)
    if sim is not None:
        text, n = re.subn(r"^(  sim:\s*)\{.*\}", lambda m: m.group(1) + fm(sim), text, count=1, flags=re.M)
        if n != 1:
            raise SystemExit(f"{config_path}: expected a 'realtime.sim: {{...}}' line to rewrite, found none")
    if lock_memory is not None:
        text, n = re.subn(r"^(  lock_memory:\s*)\w+", lambda m: m.group(1) + ("true" if lock_memory else "false"),
                          text, count=1, flags=re.M)
        if n != 1:
            raise SystemExit(f"{config_path}: expected a 'realtime.lock_memory' line to rewrite, found none")
    if arms is not None:
        for arm, rt in arms.items():
            # Drop an existing rt line of the arm, then put ours right under the arm's key.
            a = re.search(rf"^  {arm}:\s*\n", text, re.M)
            if not a:
                raise SystemExit(f"{config_path}: expected arms.{arm} to rewrite its rt settings, found none")
            body = re.match(r"((?:    .*\n?)*)", text[a.end():])
            block = re.sub(r"^    rt:.*\n", "", body.group(1), flags=re.M)
            text = text[:a.end()] + f"    rt: {fm(rt)}\n" + block + text[a.end() + len(body.group(1)):]
    with open(path, "w", encoding="utf-8") as f:
        f.write(text)
    return path


def robot_config_text(text: str, source: str, host: str, port: int) -> str:
    """docs/robot_udp.md "One configuration file for both processes": the config's `backend:`
    block becomes the instance `sim` (the robot process's simulation, telemand-robot --backend sim)
    beside the instance `robot` (plugin robot_udp at host:port, connect and recover timeouts for a
    busy machine), the daemon's default_backend."""
    m = re.search(r"^backend:\n((?:[ ].*\n)*)", text, re.M)
    if not m:
        raise SystemExit(f"{source}: expected a top-level 'backend:' block to rewrite, found none")
    sim_block = "".join("  " + line + "\n" for line in m.group(1).splitlines())
    new = ("backends:\n  sim:\n" + sim_block + "  robot:\n    plugin: robot_udp\n"
           f"    options: {{host: {host}, base_port: {port}, connect_timeout_ms: 5000, recover_timeout_ms: 3000}}\n" + "default_backend: robot\n")
    return text[:m.start()] + new + text[m.end():]


def write_robot_config(config_path: str, dst: str, host: str, port: int) -> str:
    with open(dst, "w", encoding="utf-8") as f:
        f.write(robot_config_text(slurp(config_path), config_path, host, port))
    return dst


def variants(period_us: float) -> dict[str, dict]:
    """The placement/priority variants measured for docs/BENCHMARKS.md (None: keep the config's)."""
    def arms_with(f):
        return {arm: f(i, default_arm_rt(i, period_us)) for i, arm in enumerate(ARMS)}

    return {
        "shipped": {},
        "sim-cpu0-arms-cpu1": {"sim": {**DEFAULT_SIM, "cpu": 0},
                               "arms": arms_with(lambda i, d: {**d, "cpu": 1})},
        "per-side": {"arms": arms_with(lambda i, d: {**d, "cpu": 0 if i < 2 else 1})},
        "sim-cpu0-per-side": {"sim": {**DEFAULT_SIM, "cpu": 0},
                              "arms": arms_with(lambda i, d: {**d, "cpu": 0 if i < 2 else 1})},
        "arms-above-sim": {"arms": arms_with(lambda i, d: {**d, "priority": 90})},
        "no-stagger": {"arms": arms_with(lambda i, d: {**d, "phase_us": 0})},
        "no-mlock": {"lock_memory": False},
    }


# ------------------------------------------------------------------------------------------------
# Running


def run_cyclictest(threads: list[tuple[int, float]], seconds: float, period_us: float, hist_us: int,
                   workdir: str, tag: str) -> list[CtThread]:
    """One single-thread cyclictest process per daemon thread (priority, phase_us), all at once,
    each woken at its phase within the period (--secaligned: the same full-second origin for
    all, so the relative phases are the daemon's); returns their histograms in that order."""
    procs = []
    for i, (prio, phase_us) in enumerate(threads):
        out = open(os.path.join(workdir, f"{tag}_t{i}.txt"), "w")
        cmd = ["cyclictest", "-q", "-m", "-t", "1", "-p", str(prio), "-i", str(int(period_us)),
               "-D", f"{int(seconds)}", "-h", str(hist_us), f"--secaligned={int(round(phase_us))}"]
        procs.append((cmd, out, subprocess.Popen(cmd, stdout=out, stderr=subprocess.STDOUT)))
    result = []
    for cmd, out, p in procs:
        rc = p.wait()
        out.close()
        text = slurp(out.name)
        if rc != 0:
            raise SystemExit(f"{' '.join(cmd)} exited {rc}:\n{text[-2000:]}")
        result.append(parse_cyclictest(text)[0])
    return result


def mirror_threads(sim: dict, arms_rt: dict[str, dict]) -> tuple:
    """The daemon's realtime threads as cyclictest twins: (priority, phase_us), the simulation
    thread first, then the arms in ARMS order."""
    return tuple([(sim["priority"], float(sim["phase_us"]))] +
                 [(arms_rt[a]["priority"], float(arms_rt[a]["phase_us"])) for a in ARMS])


def run_daemon(telemand: str, config: str, seconds: float, workdir: str, tag: str,
               extra_env: dict | None = None) -> dict[str, dict[str, float]]:
    report = os.path.join(workdir, f"{tag}_report.json")
    log = open(os.path.join(workdir, f"{tag}_daemon.log"), "w")
    cmd = [telemand, "--config", config, "--clock", "realtime", "--duration", f"{seconds:g}",
           "--instance", f"rtfloor{os.getpid()}", "--report", report]
    env = dict(os.environ, **(extra_env or {}))
    rc = subprocess.call(cmd, stdout=log, stderr=subprocess.STDOUT, env=env)
    log.close()
    if not os.path.exists(report):
        raise SystemExit(f"{' '.join(cmd)} exited {rc} without a report; log {log.name}:\n{slurp(log.name)[-2000:]}")
    if rc != 0:  # e.g. an arm fault: the wake-up figures are still the run's; say so
        print(f"rt_floor: warning: {tag}: the daemon exited {rc} (log {log.name}, kept with --keep)", file=sys.stderr)
    return parse_report(slurp(report), report)


def floors_for(before: list[CtThread], after: list[CtThread]) -> dict[str, CtThread]:
    """Each arm's floor: its cyclictest twin (same priority and phase) of the runs before and after."""
    return {arm: before[1 + i].merged(after[1 + i]) for i, arm in enumerate(ARMS)}


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--build", default="build", help="build directory (daemon/telemand in it)")
    ap.add_argument("--config", default="config/telemand.yaml")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--seconds", type=float, default=20, help="length of each cyclictest / daemon run (60 for the docs)")
    ap.add_argument("--histogram-us", type=int, default=20000, help="cyclictest -h size (µs)")
    ap.add_argument("--variant", action="append", default=[],
                    help="realtime-settings variant of the config (repeatable; 'list' lists them); default: shipped")
    ap.add_argument("--device-config", help="a daemon config whose arm devices clock the cycle "
                    "(adds a device-clocked daemon run to every round)")
    ap.add_argument("--robot-cmd", help="command started before each device-clocked run and stopped after it "
                    "(the robot process serving --device-config's arms)")
    ap.add_argument("--device-clocked", action="store_true",
                    help="add a device-clocked daemon run to every round: the arms on the robot process "
                    "(telemand-robot on loopback, docs/robot_udp.md) with the config's realtime settings")
    ap.add_argument("--robot-port", type=int, default=47700, help="the robot process's base port (--device-clocked)")
    ap.add_argument("--write-robot-config", nargs=2, metavar=("CONFIG", "OUT"),
                    help="no run: write CONFIG rewritten for the robot process (both instances) to OUT")
    ap.add_argument("--robot-host", default="127.0.0.1", help="robot_udp host in --write-robot-config")
    ap.add_argument("--json", help="write every figure here")
    ap.add_argument("--keep", action="store_true", help="keep the work directory (raw outputs)")
    ap.add_argument("--table-from", nargs="+", metavar="FILE",
                    help="no run: CT_BEFORE.txt CT_AFTER.txt REPORT.json [PRIO] — print the table of one daemon run "
                    "against two cyclictest outputs (all arms compared with the given cyclictest files)")
    args = ap.parse_args(argv)

    if args.write_robot_config:
        write_robot_config(args.write_robot_config[0], args.write_robot_config[1], args.robot_host, args.robot_port)
        return 0
    if args.table_from:
        if len(args.table_from) != 3:
            ap.error("--table-from: expected CT_BEFORE.txt CT_AFTER.txt REPORT.json")
        b, a, r = args.table_from
        ct = pooled(parse_cyclictest(slurp(b)) + parse_cyclictest(slurp(a)))
        daemon = parse_report(slurp(r), r)
        rows = ratio_rows(daemon, {arm: ct for arm in ARMS})
        print_table(f"{r} against {b} + {a} (all threads pooled)", rows)
        return 0

    period_us, _, _ = read_rt_settings(slurp(args.config))
    all_variants = variants(period_us)
    if "list" in args.variant:
        for k, v in all_variants.items():
            print(k, json.dumps(v))
        return 0
    names = args.variant or ["shipped"]
    for n in names:
        if n not in all_variants:
            ap.error(f"--variant: expected one of {', '.join(all_variants)}, found {n!r}")
    if shutil.which("cyclictest") is None:
        print("rt_floor: cyclictest not found: install Debian rt-tests (make deps)", file=sys.stderr)
        return 2
    telemand = os.path.join(args.build, "daemon", "telemand")
    if not os.access(telemand, os.X_OK):
        print(f"rt_floor: {telemand} not found: build first (make build)", file=sys.stderr)
        return 2

    workdir = tempfile.mkdtemp(prefix="rt_floor.")
    results = {"seconds": args.seconds, "rounds": args.rounds, "variants": {}}
    try:
        configs = {}
        for n in names:
            v = all_variants[n]
            configs[n] = args.config if not v else write_variant(
                args.config, workdir, n, v.get("sim"), v.get("arms"), v.get("lock_memory"))
        kinds = [("timer", n, configs[n]) for n in names]
        robot_cmd = args.robot_cmd
        if args.device_clocked:
            robot = os.path.join(args.build, "tools", "robot", "telemand-robot")
            if not os.access(robot, os.X_OK):
                print(f"rt_floor: {robot} not found: build first (make build)", file=sys.stderr)
                return 2
            base = configs[names[0]]
            if base == args.config:  # a copy of the directory, so the config's relative paths hold
                base = write_variant(args.config, workdir, "robot", None, None, None)
            cfg = write_robot_config(base, os.path.join(os.path.dirname(base), "robot.yaml"), "127.0.0.1",
                                     args.robot_port)
            kinds.append(("device", "device-clocked", cfg))
            robot_cmd = (f"exec {robot} --config {cfg} --backend sim --bind 127.0.0.1 --port {args.robot_port} "
                         f"--report {workdir}/robot_$ROUND.json")
        elif args.device_config:
            kinds.append(("device", "device-clocked", args.device_config))
        # cyclictest mirrors each configuration's threads (priority and phase of each). Configurations
        # with the same threads share their cyclictest runs: per round, for each distinct set,
        # cyclictest and then those configurations' daemon runs; a last cyclictest run per set ends
        # the run. A daemon run of round r is compared with its set's cyclictest runs of rounds r
        # and r + 1 (just before it, and the next one).
        structure_of = {}
        structures: list[tuple] = []
        for _, n, cfg in kinds:
            _, sim, arms_rt = read_rt_settings(slurp(cfg))
            st = mirror_threads(sim, arms_rt)
            structure_of[n] = st
            if st not in structures:
                structures.append(st)

        def label(st):
            return " ".join(f"{p}@{ph:g}" for p, ph in st)

        print(f"rt_floor: {args.rounds} rounds of {args.seconds:g} s; cyclictest threads (priority@phase µs: sim, "
              "then the arms): "
              + "; ".join(label(st) for st in structures) + f"; load {os.getloadavg()[0]:.1f}", flush=True)
        cts: dict[tuple, list] = {st: [] for st in structures}
        tables: dict[str, list[list[dict]]] = {n: [] for _, n, _ in kinds}
        raw = {n: [] for _, n, _ in kinds}
        pending = []
        for r in range(args.rounds + 1):
            for si, st in enumerate(structures):
                cts[st].append(run_cyclictest(list(st), args.seconds, period_us, args.histogram_us, workdir,
                                              f"ct{r}_{si}"))
                for n, d, rr in [x for x in pending if structure_of[x[0]] == st]:
                    rows = ratio_rows(d, floors_for(cts[st][rr], cts[st][rr + 1]))
                    tables[n].append(rows)
                    raw[n].append(rows)
                    print_table(f"round {rr + 1}, {n} (load {os.getloadavg()[0]:.1f}): daemon µs (cyclictest µs) "
                                "ratio", rows)
                    sys.stdout.flush()
                pending = [x for x in pending if structure_of[x[0]] != st]
                if r == args.rounds:
                    continue
                for kind, n, cfg in kinds:
                    if structure_of[n] != st:
                        continue
                    robot = None
                    if kind == "device" and robot_cmd:
                        log = open(os.path.join(workdir, f"r{r}_robot.log"), "w")
                        robot = subprocess.Popen(robot_cmd.replace("$ROUND", str(r)), shell=True,
                                                 start_new_session=True, stdout=log, stderr=subprocess.STDOUT)
                        log.close()
                        time.sleep(1.0)
                    try:
                        pending.append((n, run_daemon(telemand, cfg, args.seconds, workdir, f"r{r}_{n}"), r))
                    finally:
                        if robot is not None:
                            os.killpg(robot.pid, signal.SIGTERM)
                            robot.wait()
        for n, rounds in tables.items():
            print(f"\n== {n} ==")
            results["variants"][n] = {"summary": summarize(rounds), "rounds": raw[n]}
        results["cyclictest_threads"] = {n: list(st) for n, st in structure_of.items()}
        if args.json:
            with open(args.json, "w") as f:
                json.dump(results, f, indent=1)
    finally:
        if args.keep:
            print(f"rt_floor: raw outputs in {workdir}")
        else:
            shutil.rmtree(workdir, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
