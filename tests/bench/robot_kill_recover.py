#!/usr/bin/env python3
"""robot_kill_recover: the robot process killed and restarted under a running daemon (issue #11).

    python3 tests/bench/robot_kill_recover.py [--build build] [--kills 3] [--watchdog-ms W]
                                              [--port 47400] [--keep]

The shipped configuration rewritten for the robot process (docs/robot_udp.md "One configuration
file for both processes", as tests/bench/rt_floor.py --write-robot-config), `telemand-robot` and the
realtime daemon on the demo scenario; once every arm tracks, `telemandctl record` records the four
sample rings (CSV). Then, KILLS times, 12 s apart: SIGKILL of the robot, the robot restarted 1 s
later, `telemandctl recover all` 0.5 s after that. Per kill and arm it prints the arm's fault event
(`backend_fault`, from `telemandctl events --json`) after the kill and after the arm's last sample
before it, the largest per-cycle step of the written torque (`tau_Nm_*`) from 1 s before the kill to
5 s after the recover request, and telemandctl's time from the request to tracking. Root (SCHED_FIFO)
recommended; figures are printed, never asserted (not part of `make test`).
"""
import argparse, collections, csv, importlib.util, json, os, shutil, signal, subprocess, sys, tempfile, time

ARMS = ["operator_left", "operator_right", "avatar_left", "avatar_right"]
SRC = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--build", default=os.path.join(SRC, "build"))
    ap.add_argument("--kills", type=int, default=3)
    ap.add_argument("--watchdog-ms", type=float, help="devices.clock_watchdog_ms (default: the configuration's)")
    ap.add_argument("--port", type=int, default=47400)
    ap.add_argument("--keep", action="store_true")
    a = ap.parse_args()
    robot_exe = os.path.join(a.build, "tools", "robot", "telemand-robot")
    ctl = os.path.join(a.build, "tools", "telemandctl", "telemandctl")
    daemon = os.path.join(a.build, "daemon", "telemand")
    for x in (robot_exe, ctl, daemon):
        if not os.access(x, os.X_OK):
            sys.exit(f"robot_kill_recover: {x} not found: build first (make build)")
    spec = importlib.util.spec_from_file_location("rt_floor", os.path.join(SRC, "tests", "bench", "rt_floor.py"))
    rt_floor = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(rt_floor)
    out = tempfile.mkdtemp(prefix="robot_kill_recover.")
    for d in ("urdf", "scenarios"):
        shutil.copytree(os.path.join(SRC, "config", d), os.path.join(out, d))
    cfg = os.path.join(out, "robot.yaml")
    text = rt_floor.robot_config_text(rt_floor.slurp(os.path.join(SRC, "config", "telemand.yaml")),
                                      "config/telemand.yaml", "127.0.0.1", a.port)
    if a.watchdog_ms:
        text += f"\ndevices: {{clock_watchdog_ms: {a.watchdog_ms:g}}}\n"
    open(cfg, "w").write(text)
    inst = "killrecover%d" % os.getpid()

    def start_robot(i):
        logf = os.path.join(out, f"robot{i}.log")
        p = subprocess.Popen([robot_exe, "--config", cfg, "--backend", "sim", "--port", str(a.port),
                              "--report", os.path.join(out, f"robot{i}.json")],
                             stdout=open(logf, "w"), stderr=subprocess.STDOUT)
        for _ in range(400):
            if "serving" in open(logf).read():
                return p
            time.sleep(0.05)
        sys.exit("robot_kill_recover: the robot did not start: " + open(logf).read())

    def states():
        r = subprocess.run([ctl, "--instance", inst, "--json", "status"], capture_output=True, text=True)
        try:
            return {x["name"]: x["state"] for x in json.loads(r.stdout)["arms"]}
        except (ValueError, KeyError, TypeError):
            return {}

    robot = start_robot(0)
    duration = 40 + a.kills * 25
    d = subprocess.Popen([daemon, "--config", cfg, "--clock", "realtime", "--duration", str(duration), "--instance", inst,
                          "--scenario", os.path.join(out, "scenarios", "demo.yaml"), "--report",
                          os.path.join(out, "daemon.json")], stdout=open(os.path.join(out, "daemon.log"), "w"),
                         stderr=subprocess.STDOUT)
    t0 = time.monotonic()
    while time.monotonic() - t0 < 60:
        s = states()
        if len(s) == 4 and all(v == "tracking" for v in s.values()):
            break
        time.sleep(0.1)
    else:
        sys.exit(f"robot_kill_recover: not every arm tracking within 60 s: {states()} (outputs in {out})")
    csvf = os.path.join(out, "samples.csv")
    rec = subprocess.Popen([ctl, "--instance", inst, "record", "--out", csvf, "--duration", str(duration)],
                           stdout=subprocess.DEVNULL, stderr=open(os.path.join(out, "record.log"), "w"))
    kills = []
    for k in range(a.kills):
        time.sleep(12)
        kill_ns = time.monotonic_ns()  # CLOCK_MONOTONIC: the daemon's clock
        robot.send_signal(signal.SIGKILL)
        robot.wait()
        time.sleep(1.0)
        robot = start_robot(k + 1)
        time.sleep(0.5)
        req_ns = time.monotonic_ns()
        r = subprocess.run([ctl, "--instance", inst, "recover", "all", "--timeout", "20"], capture_output=True, text=True)
        kills.append((kill_ns, req_ns, r.returncode, [l for l in r.stdout.splitlines() if "after the request" in l]))
    ev = [json.loads(l) for l in subprocess.run([ctl, "--instance", inst, "events", "--json"], capture_output=True,
                                                text=True).stdout.splitlines() if l.strip()]
    d.wait()
    rec.wait()
    robot.send_signal(signal.SIGINT)
    robot.wait()
    rows = collections.defaultdict(list)
    with open(csvf) as f:
        for x in csv.DictReader(f):
            rows[x["arm"]].append((int(x["stamp_ns"]), [float(x[f"tau_Nm_{j}"]) for j in range(7)]))
    for i, (kill_ns, req_ns, rc, lines) in enumerate(kills):
        print(f"kill {i + 1}: recover all exit {rc}")
        for arm in ARMS:
            f = next((e for e in ev if e["arm"] == arm and e["code_name"] == "backend_fault" and e["stamp_ns"] > kill_ns - 5e8), None)
            s = rows.get(arm, [])
            before = [x for x in s if f and x[0] < f["stamp_ns"]]
            win = [x for x in s if kill_ns - 1e9 <= x[0] <= req_ns + 5e9]
            step = max((max(abs(p - q) for p, q in zip(u[1], v[1])) for u, v in zip(win, win[1:])), default=0.0)
            fault = (f"fault {(f['stamp_ns'] - kill_ns) * 1e-6:.2f} ms after the kill, "
                     f"{(f['stamp_ns'] - before[-1][0]) * 1e-6:.2f} ms after its last sample" if f and before else "NO FAULT EVENT")
            print(f"  {arm:15s} {fault}; largest written-torque step {step:.3f} Nm per cycle")
        for l in lines:
            print("   ", l)
    print("daemon exit", d.returncode, "(1: faults were latched during the run)")
    if a.keep:
        print("outputs kept in", out)
    else:
        shutil.rmtree(out)


if __name__ == "__main__":
    main()
