#!/usr/bin/env python3
"""udp_impair_delay: the delay udp_impair really gives on this machine (docs/BENCHMARKS.md).

A client sends a datagram every millisecond to a `udp_impair --relay` on loopback; an echo server
behind it answers each at once; the client measures each round trip (two passes through the
proxy: 2 x (delay + U[0, jitter)) expected, mean 2 delay + jitter) and counts the datagrams that
did not come back (two independent losses: 1 - (1 - P)^2 expected). The same run without the
proxy gives the loopback baseline. Prints the figures; asserts nothing. Run it as root with
`chrt -f 80` for realtime figures.

usage: tests/bench/udp_impair_delay.py [--build DIR] [--seconds S] [--delay-ms D] [--jitter-ms J]
                                      [--loss P] [--proxy-priority N]
"""

import argparse
import os
import select
import socket
import statistics
import subprocess
import sys
import threading
import time


def echo_server(sock, stop):
    while not stop.is_set():
        r, _, _ = select.select([sock], [], [], 0.1)
        if r:
            data, addr = sock.recvfrom(2048)
            sock.sendto(data, addr)


def run(target, seconds, period_s=0.001):
    """Sends one 64-byte datagram per period to target; returns (round trips in µs, sent)."""
    c = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    c.bind(("127.0.0.1", 0))
    c.setblocking(False)
    sent_at = {}
    rtts = []
    n = int(seconds / period_s)
    t0 = time.monotonic()
    for k in range(n):
        due = t0 + k * period_s
        while True:
            now = time.monotonic()
            if now >= due:
                break
            r, _, _ = select.select([c], [], [], due - now)
            if r:
                drain(c, sent_at, rtts)
        sent_at[k] = time.monotonic_ns()
        c.sendto(k.to_bytes(8, "little") + bytes(56), target)
        drain(c, sent_at, rtts)
    end = time.monotonic() + 0.2
    while time.monotonic() < end:
        r, _, _ = select.select([c], [], [], 0.05)
        if r:
            drain(c, sent_at, rtts)
    c.close()
    return rtts, n


def drain(c, sent_at, rtts):
    while True:
        try:
            data = c.recv(2048)
        except BlockingIOError:
            return
        k = int.from_bytes(data[:8], "little")
        if k in sent_at:
            rtts.append((time.monotonic_ns() - sent_at.pop(k)) / 1e3)


def summary(name, rtts, n):
    rtts = sorted(rtts)
    q = lambda p: rtts[min(len(rtts) - 1, int(p * len(rtts)))]
    lost = n - len(rtts)
    print(f"| {name} | {n} | {lost} ({100.0 * lost / n:.2f} %) | {statistics.mean(rtts):.0f} | {q(0.01):.0f} | "
          f"{q(0.5):.0f} | {q(0.99):.0f} | {rtts[-1]:.0f} |")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--build", default="build")
    ap.add_argument("--seconds", type=float, default=10)
    ap.add_argument("--delay-ms", type=float, default=0.3)
    ap.add_argument("--jitter-ms", type=float, default=0.2)
    ap.add_argument("--loss", type=float, default=0.01)
    ap.add_argument("--proxy-priority", type=int, default=90)
    a = ap.parse_args()
    exe = os.path.join(a.build, "tools", "udp_impair", "udp_impair")
    if not os.access(exe, os.X_OK):
        sys.exit(f"udp_impair_delay: {exe} not found: build first")
    srv = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    srv.bind(("127.0.0.1", 0))
    stop = threading.Event()
    threading.Thread(target=echo_server, args=(srv, stop), daemon=True).start()
    probe = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    probe.bind(("127.0.0.1", 0))
    port = probe.getsockname()[1]
    probe.close()
    cmd = [exe, "--relay", f"127.0.0.1:{port}=127.0.0.1:{srv.getsockname()[1]}", "--delay-ms", str(a.delay_ms),
           "--jitter-ms", str(a.jitter_ms), "--loss", str(a.loss), "--rt-priority", str(a.proxy_priority)]
    proxy = subprocess.Popen(cmd, stderr=subprocess.PIPE, text=True)
    time.sleep(0.3)
    print(f"udp_impair_delay: {a.seconds:g} s at 1 kHz; proxy: delay {a.delay_ms} ms, jitter {a.jitter_ms} ms, "
          f"loss {a.loss} per direction; expected round trip through it: mean {2 * a.delay_ms + a.jitter_ms:.3f} ms, "
          f"range [{2 * a.delay_ms:.3f}, {2 * (a.delay_ms + a.jitter_ms):.3f}) ms plus the baseline; "
          f"expected loss {100 * (1 - (1 - a.loss) ** 2):.2f} %")
    print("| path | sent | not back | mean µs | p1 µs | p50 µs | p99 µs | max µs |")
    print("|---|---|---|---|---|---|---|---|")
    base, nb = run(srv.getsockname(), a.seconds)
    summary("loopback, direct", base, nb)
    via, nv = run(("127.0.0.1", port), a.seconds)
    summary("through udp_impair", via, nv)
    proxy.terminate()
    _, err = proxy.communicate()
    stop.set()
    for line in err.splitlines():
        if "release late" in line or line.startswith("udp_impair: in "):
            print(line)


if __name__ == "__main__":
    main()
