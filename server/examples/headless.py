#!/usr/bin/env python3
"""Run the paper's 1 Hz sine with each controller on a pealab server and print e_rms and the
largest error of the last period, using only the Python standard library.

    python3 server/examples/headless.py [http://127.0.0.1:8080] [TOKEN]
"""
import json
import sys
import time
import urllib.error
import urllib.request

BASE = sys.argv[1] if len(sys.argv) > 1 else "http://127.0.0.1:8080"
TOKEN = sys.argv[2] if len(sys.argv) > 2 else None


def call(method, path, body=None):
    headers = {"Content-Type": "application/json"}
    if TOKEN:
        headers["Authorization"] = "Bearer " + TOKEN
    data = None if body is None else json.dumps(body).encode()
    req = urllib.request.Request(BASE + path, data=data, method=method, headers=headers)
    try:
        with urllib.request.urlopen(req) as res:
            return json.load(res)
    except urllib.error.HTTPError as e:  # 4xx/5xx: {"error": ..., "field": ...}
        sys.exit(f"{method} {path}: {e.code} {json.load(e)}")


preset = next(p["experiment"] for p in call("GET", "/api/presets") if p["id"] == "sine_1hz")
for controller in ("open_loop", "pid_dob", "asmc", "olnn_smc"):
    run = call("POST", "/api/runs", dict(preset, name=f"1 Hz {controller}", controller={"type": controller}))
    while (detail := call("GET", f"/api/runs/{run['id']}"))["status"] in ("queued", "running"):
        time.sleep(0.05)
    # The last period at full resolution (5000 samples), e = x - xd.
    trace = call("GET", f"/api/runs/{run['id']}/trace?channels=e&from=4&to=5")
    e = [v for v in trace["columns"]["e"] if v is not None]
    print(f"run {run['id']:4d} {controller:10s} {detail['status']:9s} "
          f"e_rms {detail['metrics']['e_rms'] * 1e3:9.2f} nm   max|e| {max(map(abs, e)) * 1e3:9.2f} nm")
