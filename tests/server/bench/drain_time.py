#!/usr/bin/env python3
"""How long SIGTERM takes while big results are being saved: 2 workers, each in a fast olnn_smc
run of DURATION s (default 60: 300,500 samples x 22 channels) past half way; prints the time
from the signal to exit and what the next start finds. Compare with a container runtime's stop
timeout (10 s by default; docker/compose.yaml sets stop_grace_period: 30s).

usage: tests/server/bench/drain_time.py [--bin build/pealab] [DURATION]
"""
import argparse
import os
import signal
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "integration"))
import harness  # noqa: E402

ap = argparse.ArgumentParser()
ap.add_argument("--bin", default=os.environ.get("PEALAB_BIN", "build/pealab"))
ap.add_argument("duration", nargs="?", type=float, default=60.0)
args = ap.parse_args()
harness.PEALAB = os.path.abspath(args.bin)
harness.WEB_ROOT = ""
big = {"name": "big", "duration": args.duration, "settle": 0.1, "dt": 0.0002,
       "controller": {"type": "olnn_smc", "params": {}}}
s = harness.Server(workers=2).start()
ids = [s.post("/api/runs", big)[1]["id"] for _ in range(2)]
while True:
    runs = [s.get(f"/api/runs/{i}")[1] for i in ids]
    if all(r["status"] == "running" and r["progress"] > 0.5 for r in runs):
        break
    time.sleep(0.05)
t0 = time.monotonic()
s.proc.send_signal(signal.SIGTERM)
s.proc.wait(120)
print(f"SIGTERM to exit: {time.monotonic() - t0:.2f} s (exit {s.proc.returncode}; 2 runs of {args.duration} s "
      f"olnn_smc past half way)")
s._close_pipes()
s2 = harness.Server(db_dir=s.dir).start()
for i in ids:
    r = s2.get(f"/api/runs/{i}")[1]
    print(f"run {i}: {r['status']}, {r['samples']} samples stored")
s2.cleanup()
