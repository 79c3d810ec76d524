#!/usr/bin/env python3
"""The parser and ratio table of tests/bench/rt_floor.py against canned inputs, every expected
figure worked out by hand (no cyclictest, no daemon run, no timing: it cannot flake).

tests/bench/data/cyclictest_before.txt (cyclictest -q -h 2000 format, 2 threads):
  thread 0: 10 µs x50, 20 µs x40, 30 µs x9, 1500 µs x1; no overflow; max 1500
  thread 1: 12 µs x90, 40 µs x8; 2 overflows (>= 2000 µs); max 30000
tests/bench/data/cyclictest_after.txt (1 thread, after a "WARN:" line): 11 µs x100, max 11
Pooled: 300 samples: 10:50, 11:100, 12:90, 20:40, 30:9, 40:8, 1500:1, overflow 2; max 30000.
  p50  : rank ceil(0.5 * 300) = 150; cumulative 50 (10), 150 (11) -> bucket [11, 12) -> 12 µs
  p99  : rank 297; cumulative 50, 150, 240 (12), 280 (20), 289 (30), 297 (40) -> 41 µs
  p99.9: rank ceil(299.7) = 300 > 298 counted below 2000 µs -> in the overflow: max 30000, '>'
  max  : 30000
Thread 0 alone (100 samples): p99 rank 99 -> cumulative 50, 90, 99 (30) -> 31 µs; p99.9 rank 100
  -> 1500 µs, in the daemon's first octave [1024, 2048) µs of 128 µs sub-buckets: [1408, 1536)
  -> 1536 µs.
tests/bench/data/run_report.json: operator_left wake median 15 µs, p99 82 µs, p99.9 45 ms, max
  60 ms -> ratios 15/12 = 1.25, 82/41 = 2.00, 45000/30000 = 1.50, 60000/30000 = 2.00;
  avatar_left 12 µs, 41 µs, 30 ms, 30 ms -> 1.00 each.
"""

import importlib.util
import io
import os
import subprocess
import sys
import tempfile
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
DATA = os.path.join(HERE, "data")
SCRIPT = os.path.join(HERE, "rt_floor.py")
SOURCE_DIR = os.environ.get("TELEMAND_SOURCE_DIR", os.path.dirname(os.path.dirname(HERE)))
TELEMAND = os.environ.get("TELEMAND_EXE", "")

spec = importlib.util.spec_from_file_location("rt_floor", SCRIPT)
rf = importlib.util.module_from_spec(spec)
spec.loader.exec_module(rf)


def read(name):
    with open(os.path.join(DATA, name), encoding="utf-8") as f:
        return f.read()


class DaemonBuckets(unittest.TestCase):
    # rt/include/telemand/rt/periodic.hpp: 1 µs buckets to 1024 µs, then 8 per octave.
    def test_linear_part(self):
        self.assertEqual(rf.daemon_bucket(0), 0)
        self.assertEqual(rf.daemon_bucket(1023), 1023)
        self.assertEqual(rf.daemon_bucket_upper_us(1023), 1024)

    def test_octaves(self):
        # [1024, 2048): sub-buckets of 128 µs; [2048, 4096): 256 µs.
        self.assertEqual(rf.daemon_bucket(1024), 1024)
        self.assertEqual(rf.daemon_bucket_upper_us(1024), 1152)
        self.assertEqual(rf.daemon_bucket(2047), 1031)
        self.assertEqual(rf.daemon_bucket_lower_us(1031), 1920)
        self.assertEqual(rf.daemon_bucket_upper_us(1031), 2048)
        self.assertEqual(rf.daemon_bucket(2048), 1032)
        self.assertEqual(rf.daemon_bucket_upper_us(1032), 2304)
        # The last bucket (index 1151) is open: 1024 µs * 2^16 = 67.1 s and beyond.
        self.assertEqual(rf.daemon_bucket(10**9), 1151)
        self.assertIsNone(rf.daemon_bucket_upper_us(1151))


class Cyclictest(unittest.TestCase):
    def test_threads_totals_max_overflow(self):
        t = rf.parse_cyclictest(read("cyclictest_before.txt"))
        self.assertEqual(len(t), 2)
        self.assertEqual(t[0].hist, {10: 50, 20: 40, 30: 9, 1500: 1})
        self.assertEqual((t[0].total, t[0].overflow, t[0].max_us), (100, 0, 1500))
        self.assertEqual(t[1].hist, {12: 90, 40: 8})
        self.assertEqual((t[1].total, t[1].overflow, t[1].max_us), (100, 2, 30000))

    def test_single_thread_quantiles(self):
        t0 = rf.parse_cyclictest(read("cyclictest_before.txt"))[0]
        self.assertEqual(rf.ct_quantile_us(t0, 0.5), (11.0, False))  # rank 50 -> [10, 11)
        self.assertEqual(rf.ct_quantile_us(t0, 0.99), (31.0, False))
        self.assertEqual(rf.ct_quantile_us(t0, 0.999), (1536.0, False))
        self.assertEqual(rf.ct_quantile_us(t0, None), (1500.0, False))

    def test_pooled_quantiles(self):
        t = rf.pooled(rf.parse_cyclictest(read("cyclictest_before.txt")) +
                      rf.parse_cyclictest(read("cyclictest_after.txt")))
        self.assertEqual(t.total, 300)
        self.assertEqual(rf.ct_quantile_us(t, 0.5), (12.0, False))
        self.assertEqual(rf.ct_quantile_us(t, 0.99), (41.0, False))
        self.assertEqual(rf.ct_quantile_us(t, 0.999), (30000.0, True))
        self.assertEqual(rf.ct_quantile_us(t, None), (30000.0, False))

    def test_not_cyclictest_output(self):
        with self.assertRaisesRegex(ValueError, "expected histogram rows"):
            rf.parse_cyclictest("T: 0 ( 1234) P:80 I:1000 C: 100 Min: 3 Act: 5 Avg: 6 Max: 40\n")
        text = read("cyclictest_after.txt").replace("# Max Latencies: 00011\n", "")
        with self.assertRaisesRegex(ValueError, "'# Max Latencies:' line"):
            rf.parse_cyclictest(text)
        with self.assertRaisesRegex(ValueError, "line 5: expected 1 thread columns, found 2"):
            rf.parse_cyclictest(read("cyclictest_after.txt").replace("000001 000000", "000001 000000 000000", 1))


class Report(unittest.TestCase):
    def test_quantiles_in_us(self):
        d = rf.parse_report(read("run_report.json"))
        self.assertEqual(sorted(d), ["avatar_left", "operator_left"])
        self.assertEqual([d["operator_left"][k] for k in ("p50", "p99", "p99.9", "max")], [15.0, 82.0, 45000.0, 60000.0])
        self.assertEqual(d["operator_left"]["overruns"], 3)

    def test_bad_report(self):
        with self.assertRaisesRegex(ValueError, r"^r.json:1:2: expected the run report's JSON"):
            rf.parse_report("{x", "r.json")
        with self.assertRaisesRegex(ValueError, r"arms.avatar_left.wake_latency_ns.p999: expected a number"):
            rf.parse_report('{"arms": {"avatar_left": {"wake_latency_ns": {"median": 1, "p99": 2, "max": 3}}}}')


class Table(unittest.TestCase):
    def test_ratios(self):
        ct = rf.pooled(rf.parse_cyclictest(read("cyclictest_before.txt")) +
                       rf.parse_cyclictest(read("cyclictest_after.txt")))
        rows = rf.ratio_rows(rf.parse_report(read("run_report.json")), {a: ct for a in rf.ARMS})
        self.assertEqual([r["arm"] for r in rows], ["operator_left", "avatar_left"])
        self.assertEqual([round(rows[0]["ratio"][k], 6) for k in ("p50", "p99", "p99.9", "max")], [1.25, 2.0, 1.5, 2.0])
        self.assertEqual([round(rows[1]["ratio"][k], 6) for k in ("p50", "p99", "p99.9", "max")], [1.0, 1.0, 1.0, 1.0])
        out = io.StringIO()
        summary = rf.summarize([rows], out)
        self.assertIn("| operator_left | 1.25 [1.25] | 2.00 [2.00] | 1.50 [1.50] | 2.00 [2.00] | p99 MISS, max MISS |",
                      out.getvalue())
        self.assertIn("| avatar_left | 1.00 [1.00] | 1.00 [1.00] | 1.00 [1.00] | 1.00 [1.00] | p99 ok, max ok |",
                      out.getvalue())
        self.assertEqual(summary["operator_left"]["p99"], {"median": 2.0, "worst": 2.0})

    def test_cli_table(self):
        out = subprocess.run([sys.executable, SCRIPT, "--table-from", os.path.join(DATA, "cyclictest_before.txt"),
                              os.path.join(DATA, "cyclictest_after.txt"), os.path.join(DATA, "run_report.json")],
                             check=True, capture_output=True, text=True).stdout
        self.assertIn("| operator_left | 15.0 (12.0) 1.25 | 82.0 (41.0) 2.00 | 45000 (>30000) 1.50 | 60000 (30000) 2.00 | 3 |",
                      out)
        self.assertIn("| avatar_left | 12.0 (12.0) 1.00 | 41.0 (41.0) 1.00 | 30000 (>30000) 1.00 | 30000 (30000) 1.00 | 0 |",
                      out)


class Variants(unittest.TestCase):
    def test_rewrite_of_the_shipped_config(self):
        config = os.path.join(SOURCE_DIR, "config", "telemand.yaml")
        v = rf.variants(1000.0)["sim-cpu0-per-side"]
        with tempfile.TemporaryDirectory() as tmp:
            path = rf.write_variant(config, tmp, "v", v["sim"], v["arms"], False)
            with open(path, encoding="utf-8") as f:
                text = f.read()
            _, sim, arms = rf.read_rt_settings(text)
            self.assertEqual(sim["cpu"], 0)
            # per side: operator arms on CPU 0, avatar arms on CPU 1; default phases 200..800 µs.
            self.assertEqual([arms[a]["cpu"] for a in rf.ARMS], [0, 0, 1, 1])
            self.assertEqual([arms[a]["phase_us"] for a in rf.ARMS], [200.0, 400.0, 600.0, 800.0])
            self.assertIn("  lock_memory: false", text)
            if TELEMAND:  # the daemon accepts the rewritten file
                r = subprocess.run([TELEMAND, "--config", path, "--check-config"], capture_output=True, text=True)
                self.assertEqual(r.returncode, 0, r.stdout + r.stderr)

    def test_cyclictest_twins_of_the_shipped_config(self):
        # daemon/src/config.cpp: arms at priority 80, phases period * (i + 1) / 5; the simulation
        # thread at realtime.sim (config/telemand.yaml: priority 85, phase 0).
        with open(os.path.join(SOURCE_DIR, "config", "telemand.yaml"), encoding="utf-8") as f:
            _, sim, arms = rf.read_rt_settings(f.read())
        self.assertEqual(rf.mirror_threads(sim, arms),
                         ((85, 0.0), (80, 200.0), (80, 400.0), (80, 600.0), (80, 800.0)))
        before = [rf.CtThread() for _ in range(5)]
        after = [rf.CtThread() for _ in range(5)]
        for i in range(5):
            before[i].hist, before[i].total, before[i].max_us = {10 * i: 1}, 1, 10 * i
            after[i].hist, after[i].total, after[i].max_us = {10 * i + 1: 1}, 1, 10 * i + 1
        floors = rf.floors_for(before, after)  # each arm: its twin (index 1 + arm), both runs
        self.assertEqual(floors["avatar_left"].hist, {30: 1, 31: 1})
        self.assertEqual(floors["operator_left"].max_us, 11)

    def test_robot_config(self):
        # docs/robot_udp.md: the backend block becomes instance sim, beside instance robot.
        text = "instance: x\nbackend:\n  plugin: sim_ode   # comment\n  options:\n    contact: {mu: 0.5}\n\noperator:\n  a: 1\n"
        out = rf.robot_config_text(text, "t.yaml", "169.254.41.2", 47600)
        self.assertEqual(out, "instance: x\nbackends:\n  sim:\n    plugin: sim_ode   # comment\n    options:\n"
                              "      contact: {mu: 0.5}\n  robot:\n    plugin: robot_udp\n"
                              "    options: {host: 169.254.41.2, base_port: 47600, connect_timeout_ms: 5000, recover_timeout_ms: 3000}\n"
                              "default_backend: robot\n"
                              "\noperator:\n  a: 1\n")
        with self.assertRaisesRegex(SystemExit, "t.yaml: expected a top-level 'backend:' block"):
            rf.robot_config_text("backends:\n  a: {}\n", "t.yaml", "h", 1)


if __name__ == "__main__":
    unittest.main(verbosity=2)
