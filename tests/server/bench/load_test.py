#!/usr/bin/env python3
"""The server under load (issue 8), measured: loopback only, bounded in time and count.

Starts `pealab serve` (temporary database, logs at warn), records a big run (20 s at dt 2e-4
with olnn_smc: 100,500 samples x 22 channels) and a live realtime run, then runs one load after
another while a probe GETs /api/health every 10 ms (a new connection each time) and a sampler
reads the server's VmRSS from /proc/PID/status every 100 ms:

  idle         nothing else
  viewers      240 WebSocket viewers of the live run that never read (late joiners: the run is
               already seconds in), from 8 loopback addresses (30 each, under the per-address limit)
  traces       8 clients GETting the whole big trace (2.2 M values, ~40 MB of JSON) back to back
  replays      6 WebSocket clients replaying the big run with max_points=2000 back to back
  flood        8 clients POSTing small runs and PATCHing the live run's gains back to back
  slowloris    256 connections from one address trickling a header byte every 2 s

Prints, per load: health probes, median / p99 / max latency (ms), peak RSS (MB) and what the
load clients got. Targets (issue 8): health p99 < 50 ms and RSS < 300 MB under each.

usage: tests/server/bench/load_test.py [--bin build/pealab] [--seconds 10]
"""
import argparse
import json
import os
import socket
import statistics
import sys
import threading
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "integration"))
import harness  # noqa: E402

BIG = {"name": "big", "duration": 20.0, "settle": 0.1, "dt": 0.0002, "seed": 1,
       "reference": {"type": "sine", "amplitude": 2.0, "frequency": 1.0, "offset": 5.0},
       "controller": {"type": "olnn_smc", "params": {}}}


def rss_mb(pid):
    with open(f"/proc/{pid}/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024
    return 0.0


def health_once(port):
    t0 = time.monotonic()
    try:
        with socket.create_connection(("127.0.0.1", port), timeout=5) as c:
            c.sendall(b"GET /api/health HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n\r\n")
            out = b""
            while True:
                chunk = c.recv(4096)
                if not chunk:
                    break
                out += chunk
        ok = out.startswith(b"HTTP/1.1 200")
    except OSError:
        ok = False
    return (time.monotonic() - t0) * 1000, ok


class Probe:
    """Health latency and RSS while a load runs."""

    def __init__(self, port, pid):
        self.port, self.pid = port, pid
        self.lat, self.failed, self.rss = [], 0, []
        self.stop = threading.Event()

    def __enter__(self):
        self.threads = [threading.Thread(target=self._health, daemon=True), threading.Thread(target=self._rss, daemon=True)]
        for t in self.threads:
            t.start()
        return self

    def _health(self):
        while not self.stop.is_set():
            ms, ok = health_once(self.port)
            if ok:
                self.lat.append(ms)
            else:
                self.failed += 1
            self.stop.wait(0.01)

    def _rss(self):
        while not self.stop.is_set():
            self.rss.append(rss_mb(self.pid))
            self.stop.wait(0.1)

    def __exit__(self, *exc):
        self.stop.set()
        for t in self.threads:
            t.join()

    def figures(self):
        lat = sorted(self.lat)
        p99 = lat[min(len(lat) - 1, int(0.99 * len(lat)))] if lat else float("nan")
        return {"probes": len(lat), "failed": self.failed, "median_ms": round(statistics.median(lat), 2) if lat else None,
                "p99_ms": round(p99, 2), "max_ms": round(lat[-1], 2) if lat else None,
                "rss_peak_mb": round(max(self.rss), 1) if self.rss else None}


def run_for(seconds, fn, n):
    """n threads calling fn(stop) until `seconds` pass; returns their results."""
    stop = threading.Event()
    out = []
    lock = threading.Lock()

    def loop():
        r = fn(stop)
        with lock:
            out.append(r)

    ts = [threading.Thread(target=loop, daemon=True) for _ in range(n)]
    for t in ts:
        t.start()
    time.sleep(seconds)
    stop.set()
    for t in ts:
        t.join(60)
    return out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--bin", default=os.environ.get("PEALAB_BIN", "build/pealab"))
    ap.add_argument("--seconds", type=float, default=10.0, help="length of each load")
    args = ap.parse_args()
    harness.PEALAB = os.path.abspath(args.bin)
    harness.WEB_ROOT = ""
    results = {}
    with harness.Server(workers=2, extra=["--log-level", "warn"]) as s:
        pid, port = s.proc.pid, s.port
        st, ctl = s.get("/api/controllers")
        param = next(c for c in ctl if c["type"] == "olnn_smc")["params"][0]  # a gain to PATCH in the flood
        st, r = s.post("/api/runs", BIG)
        big = s.wait_status(r["id"], timeout=120)["id"]
        st, r = s.post("/api/runs", dict(BIG, name="live", duration=120.0, pace="realtime"))
        assert st == 201, r
        live = r["id"]
        time.sleep(5.0)  # viewers join late: the live run is 5 s (25,000 samples) in

        with Probe(port, pid) as p:
            time.sleep(min(3.0, args.seconds))
        results["idle"] = p.figures()

        with Probe(port, pid) as p:
            viewers, refused = [], 0
            for i in range(240):
                try:
                    ws = harness.WebSocket("127.0.0.1", port, f"/api/runs/{live}/stream", rcvbuf=4096,
                                           source=f"127.0.1.{1 + i % 8}")
                    viewers.append(ws)
                except (harness.WebSocketError, OSError):
                    refused += 1
            time.sleep(args.seconds)
            for ws in viewers:
                ws.close()
        results["viewers"] = dict(p.figures(), clients=f"{len(viewers)} viewers open, {refused} refused")
        time.sleep(1.0)

        def traces(stop):
            codes = {}
            while not stop.is_set():
                try:
                    stc, _, _ = s.request("GET", f"/api/runs/{big}/trace", raw=True)
                except OSError:
                    stc = "error"
                codes[stc] = codes.get(stc, 0) + 1
                if stc == 503:
                    time.sleep(0.2)
            return codes

        with Probe(port, pid) as p:
            got = run_for(args.seconds, traces, 8)
        results["traces"] = dict(p.figures(), clients=merge(got))

        def replays(stop):
            got = {}
            while not stop.is_set():
                try:
                    ws = harness.WebSocket("127.0.0.1", port, f"/api/runs/{big}/stream?max_points=2000")
                    last = ws.messages()[-1]
                    kind = last["type"] if last["type"] != "error" else f"error {last.get('status')}"
                except (harness.WebSocketError, OSError) as e:
                    kind = "refused"
                got[kind] = got.get(kind, 0) + 1
                if kind != "final":
                    time.sleep(0.2)
            return got

        with Probe(port, pid) as p:
            got = run_for(args.seconds, replays, 6)
        results["replays"] = dict(p.figures(), clients=merge(got))

        def flood(stop):
            codes = {}
            i = 0
            while not stop.is_set():
                i += 1
                try:
                    if i % 2:
                        stc, _ = s.post("/api/runs", dict(BIG, name="flood", duration=0.05))
                    else:
                        value = param["default"] * (1 + 0.01 * (i % 3))
                        stc, _ = s.request("PATCH", f"/api/runs/{live}/params", {param["name"]: value})
                except OSError:
                    stc = "error"
                codes[stc] = codes.get(stc, 0) + 1
            return codes

        with Probe(port, pid) as p:
            got = run_for(args.seconds, flood, 8)
        results["flood"] = dict(p.figures(), clients=merge(got))

        with Probe(port, pid) as p:
            slow, refused = [], 0
            for _ in range(256):
                try:
                    c = socket.create_connection(("127.0.0.1", port), timeout=2, source_address=("127.0.0.2", 0))
                    c.sendall(b"GET /api/health HTTP/1.1\r\n")
                    slow.append(c)
                except OSError:
                    refused += 1
            t_end = time.monotonic() + args.seconds
            while time.monotonic() < t_end:
                for c in slow:
                    try:
                        c.sendall(b"X")  # one header byte every 2 s: progress, never an end
                    except OSError:
                        pass
                time.sleep(2.0)
            answered_503 = 0
            for c in slow:
                c.settimeout(0.01)
                try:
                    if c.recv(64).startswith(b"HTTP/1.1 503"):
                        answered_503 += 1
                except OSError:
                    pass
                c.close()
        results["slowloris"] = dict(p.figures(), clients=f"256 slow connections: {answered_503} got 503 at once")
        s.post(f"/api/runs/{live}/stop", {})

    print(json.dumps(results, indent=1))
    print()
    print("| load | health probes | median ms | p99 ms | max ms | peak RSS MB | load clients |")
    print("|---|---|---|---|---|---|---|")
    for k, v in results.items():
        print(f"| {k} | {v['probes']} ({v['failed']} failed) | {v['median_ms']} | {v['p99_ms']} | {v['max_ms']} | "
              f"{v['rss_peak_mb']} | {v.get('clients', '')} |")
    bad = [k for k, v in results.items() if not (v["p99_ms"] < 50 and v["rss_peak_mb"] < 300 and v["failed"] == 0)]
    print("\ntargets (p99 < 50 ms, RSS < 300 MB, no failed probe):", "met" if not bad else f"missed under {bad}")
    return 0


def merge(dicts):
    out = {}
    for d in dicts:
        for k, v in d.items():
            out[str(k)] = out.get(str(k), 0) + v
    return out


if __name__ == "__main__":
    sys.exit(main())
