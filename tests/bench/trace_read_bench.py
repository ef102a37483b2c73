#!/usr/bin/python3
"""Trace reads and POST -> stored, timed from outside against `pealab serve`.

Starts `pealab serve` on a free port with a fresh temporary database (default workers and
threads), POSTs --runs PID+DOB runs of 10 s at 5 kHz (settle 1 s: 55,000 samples, record set
"io"), waits until each is stored, then times with urllib, one request at a time:
  POST -> stored           POST /api/runs until GET /api/runs/{id} reads completed (polled every 2 ms)
  JSON full trace          GET /api/runs/{id}/trace?channels=t,xd,x,u
  CSV full trace           the same with format=csv
  1,000-sample window      GET ...?channels=t,xd,x,u&from=3&to=3.1998 (JSON)
Each read is repeated --repeats times (cycling over the runs); prints the median of each, in ms,
the bytes of each answer, and the server's CPU time and page faults per full JSON read (from
/proc: every thread's schedstat, the process's minor faults). Stdlib only.

    tests/bench/trace_read_bench.py [--pealab build/pealab] [--runs 3] [--repeats 9] [--port 0]
    tests/bench/trace_read_bench.py --pealab A --pealab B --rounds 3   # A and B alternately
"""
import argparse
import json
import os
import shutil
import socket
import statistics
import subprocess
import sys
import tempfile
import time
import urllib.request

RUN = {"name": "read bench", "duration": 10.0, "settle": 1.0, "dt": 0.0002,
       "reference": {"type": "sine", "amplitude": 10.0, "frequency": 1.0, "offset": 10.0},
       "controller": {"type": "pid_dob"}}
CHANNELS = "t,xd,x,u"


def free_port(lo=18400, hi=18999):
    for p in range(lo, hi):
        with socket.socket() as s:
            try:
                s.bind(("127.0.0.1", p))
                return p
            except OSError:
                continue
    raise RuntimeError("no free port in %d..%d" % (lo, hi))


def request(base, path, body=None):
    data = None if body is None else json.dumps(body).encode()
    req = urllib.request.Request(base + path, data=data, method="POST" if body is not None else "GET",
                                 headers={"Content-Type": "application/json"} if body is not None else {})
    with urllib.request.urlopen(req, timeout=60) as r:
        return r.read()


class Server:
    def __init__(self, pealab, port):
        self.dir = tempfile.mkdtemp(prefix="pealab-read-bench-")
        self.port = port or free_port()
        self.base = "http://127.0.0.1:%d" % self.port
        self.proc = subprocess.Popen([pealab, "serve", "--listen", "127.0.0.1:%d" % self.port, "--db",
                                      os.path.join(self.dir, "bench.db"), "--log-level", "warn"],
                                     stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        deadline = time.time() + 30
        while True:
            try:
                request(self.base, "/api/health")
                return
            except OSError:
                if time.time() > deadline or self.proc.poll() is not None:
                    self.close()
                    raise RuntimeError("pealab serve did not answer on port %d" % self.port)
                time.sleep(0.05)

    def close(self):
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        shutil.rmtree(self.dir, ignore_errors=True)


def post_stored(base):
    t0 = time.perf_counter()
    rid = json.loads(request(base, "/api/runs", RUN))["id"]
    while True:
        status = json.loads(request(base, "/api/runs/%d" % rid))["status"]
        if status not in ("queued", "running"):
            break
        time.sleep(0.002)
    dt = time.perf_counter() - t0
    if status != "completed":
        raise RuntimeError("run %d ended %s" % (rid, status))
    return rid, dt


def server_usage(pid):
    """(CPU seconds of every thread, minor page faults) of process pid, from /proc."""
    cpu = 0
    for tid in os.listdir("/proc/%d/task" % pid):
        try:
            with open("/proc/%d/task/%s/schedstat" % (pid, tid)) as f:
                cpu += int(f.read().split()[0])
        except OSError:  # the thread ended meanwhile
            pass
    with open("/proc/%d/stat" % pid) as f:
        minflt = int(f.read().rsplit(")", 1)[1].split()[7])
    return cpu * 1e-9, minflt


def timed(base, path):
    t0 = time.perf_counter()
    body = request(base, path)
    return time.perf_counter() - t0, body


def measure(pealab, runs, repeats, port):
    srv = Server(pealab, port)
    try:
        ids, posts = [], []
        for _ in range(runs):
            rid, dt = post_stored(srv.base)
            ids.append(rid)
            posts.append(dt)
        reads = {
            "json": "/api/runs/%d/trace?channels=" + CHANNELS,
            "csv": "/api/runs/%d/trace?format=csv&channels=" + CHANNELS,
            "window": "/api/runs/%d/trace?from=3&to=3.1998&channels=" + CHANNELS,
        }
        out = {"post": statistics.median(posts) * 1e3}
        sizes = {}
        for key, path in reads.items():
            timed(srv.base, path % ids[0])  # warm: the first read of a run pays page-cache misses
            times = []
            cpu0, faults0 = server_usage(srv.proc.pid)
            for k in range(repeats):
                dt, body = timed(srv.base, path % ids[k % len(ids)])
                times.append(dt)
            cpu1, faults1 = server_usage(srv.proc.pid)
            out[key] = statistics.median(times) * 1e3
            sizes[key] = len(body)
            if key == "json":
                out["cpu"] = (cpu1 - cpu0) / repeats * 1e3
                out["faults"] = (faults1 - faults0) / repeats
        doc = json.loads(request(srv.base, reads["json"] % ids[0]))
        w = json.loads(request(srv.base, reads["window"] % ids[0]))
        sizes["rows"], sizes["window_rows"] = doc["n"], w["n"]
        return out, sizes
    finally:
        srv.close()


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--pealab", action="append", help="binary (repeat to compare; default build/pealab)")
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--repeats", type=int, default=9)
    ap.add_argument("--rounds", type=int, default=1, help="rounds over the binaries, alternately")
    ap.add_argument("--port", type=int, default=0, help="0: the first free port from 18400")
    a = ap.parse_args()
    binaries = a.pealab or ["build/pealab"]
    results = {b: [] for b in binaries}
    sizes = {}
    for r in range(a.rounds):
        for b in binaries:
            m, sizes[b] = measure(b, a.runs, a.repeats, a.port)
            results[b].append(m)
            print("round %d %s: POST->stored %.1f ms, JSON full %.1f ms (server CPU %.1f ms, %d page faults), "
                  "CSV full %.1f ms, window %.2f ms" %
                  (r + 1, b, m["post"], m["json"], m["cpu"], m["faults"], m["csv"], m["window"]), flush=True)
    print()
    for b in binaries:
        s = sizes[b]
        med = {k: statistics.median(x[k] for x in results[b]) for k in ("post", "json", "cpu", "faults", "csv", "window")}
        print("%s (median over %d rounds; %d rows x 4 channels, JSON %d bytes, CSV %d bytes, window %d rows)" %
              (b, a.rounds, s["rows"], s["json"], s["csv"], s["window_rows"]))
        print("  POST -> stored       %7.1f ms" % med["post"])
        print("  GET JSON full trace  %7.1f ms   server CPU %.1f ms, %d page faults per read" %
              (med["json"], med["cpu"], med["faults"]))
        print("  GET CSV full trace   %7.1f ms" % med["csv"])
        print("  GET 1,000-sample     %7.2f ms" % med["window"])
    print("load average: %.2f %.2f %.2f" % os.getloadavg())
    return 0


if __name__ == "__main__":
    sys.exit(main())
