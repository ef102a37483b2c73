#!/usr/bin/env python3
"""Lockstep stage runs through a far side on loopback (a benchmark, not a test).

Starts a far side (`pealab plantd --mode lockstep`, or the C far side of server/examples/far_side
with --far-side BINARY) and `pealab serve --stages FILE`, then runs the same experiment N times on
the stage, one after the other, and once in simulation. For each stage run it prints its status,
whether its x, u and e columns equal the simulation's bit for bit, and the link's counters; then
the medians and the load average before and after.

usage: tests/server/bench/lockstep_bench.py [--build build] [--runs 20] [--experiment FILE]
           [--rt-priority P] [--rt-cpu C] [--far-rt-priority P] [--far-rt-cpu C] [--no-mlock]
           [--far-side BINARY] [--max-lost 5] [--stages FILE] [--max-consecutive-overruns N] [--json]
Defaults: server/examples/sine_1hz.json (6 s of PID+DOB at 5 kHz), a stage with the reference
converters, max_lost 5, no reply_timeout, memory locked, no RT priority. `--stages FILE` takes the
first stage of a stages file instead (its calibration, limits and reply_timeout; the address moved
to the far side's port), e.g. the walkthrough's server/examples/stages/plantd.json.
"""
import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.abspath(os.path.join(HERE, "..", "..", ".."))
sys.path.insert(0, os.path.join(ROOT, "tests", "server", "integration"))
sys.path.insert(0, os.path.join(ROOT, "tests", "server", "hil"))
import harness  # noqa: E402
from hil_procs import free_udp_port  # noqa: E402


def load():
    with open("/proc/loadavg") as f:
        return " ".join(f.read().split()[:3])


def run_rows(server, run_id):
    """x, u, e of a run's own samples (a stage run's pre- and post-roll rows, channel `roll` not 0
    where the trace has one, are the ramps from and back to safe_u)."""
    st, t = server.get(f"/api/runs/{run_id}/trace?channels=x,u,e")
    st, r = server.get(f"/api/runs/{run_id}/trace?channels=roll")
    if st == 200 and "roll" in r.get("columns", {}):
        keep = [i for i, v in enumerate(r["columns"]["roll"]) if v == 0]
        return {c: [t["columns"][c][i] for i in keep] for c in ("x", "u", "e")}
    return t["columns"]


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--build", default="build")
    ap.add_argument("--runs", type=int, default=20)
    ap.add_argument("--experiment", default=os.path.join(ROOT, "server", "examples", "sine_1hz.json"))
    ap.add_argument("--rt-priority", type=int, default=0, help="pealab serve --rt-priority (0: none)")
    ap.add_argument("--rt-cpu", type=int, default=-1)
    ap.add_argument("--far-rt-priority", type=int, default=0, help="far side --rt-priority (0: none)")
    ap.add_argument("--far-rt-cpu", type=int, default=-1)
    ap.add_argument("--no-mlock", action="store_true")
    ap.add_argument("--far-side", default="", help="a far side binary taking plantd's flags (default: pealab plantd)")
    ap.add_argument("--max-lost", type=int, default=5)
    ap.add_argument("--max-consecutive-overruns", type=int, default=None,
                    help="the stage runs' realtime.max_consecutive_overruns (default: the server's)")
    ap.add_argument("--stages", default="", help="take the first stage of this stages file (address moved)")
    ap.add_argument("--json", action="store_true", help="print the summary as one JSON line too")
    a = ap.parse_args()

    pealab = os.path.abspath(os.path.join(a.build, "pealab"))
    harness.PEALAB = pealab
    with open(a.experiment) as f:
        exp = json.load(f)
    exp.pop("scenario", None)  # a scenario tag would be dropped with a warning on a changed config
    work = tempfile.mkdtemp(prefix="pealab-lockstep-")
    port = free_udp_port()
    far_cmd = ([a.far_side] if a.far_side else [pealab, "plantd"]) + [
        "--listen", f"127.0.0.1:{port}", "--mode", "lockstep", "--watchdog-ms", "100"]
    if a.far_rt_priority:
        far_cmd += ["--rt-priority", str(a.far_rt_priority)]
    if a.far_rt_cpu >= 0:
        far_cmd += ["--rt-cpu", str(a.far_rt_cpu)]
    far_log = open(os.path.join(work, "far.log"), "w+")
    far = subprocess.Popen(far_cmd, stdout=far_log, stderr=subprocess.STDOUT)
    if a.stages:
        with open(a.stages) as f:
            stage = json.load(f)["stages"][0]
        stage.update(name="bench-1", address=f"127.0.0.1:{port}")
    else:
        stage = {"name": "bench-1", "backend": "udp", "address": f"127.0.0.1:{port}",
                 "safety": {"u_min": 0.0, "u_max": 10.0, "max_slew": 2000.0, "x_min": -0.5, "x_max": 16.0,
                            "safe_u": 0.0, "ramp_time": 0.1, "max_lost": a.max_lost}}
    stages = os.path.join(work, "stages.json")
    with open(stages, "w") as f:
        json.dump({"stages": [stage]}, f)
    args = ["--stages", stages]
    if a.rt_priority:
        args += ["--rt-priority", str(a.rt_priority)]
    if a.rt_cpu >= 0:
        args += ["--rt-cpu", str(a.rt_cpu)]
    if a.no_mlock:
        args.append("--no-mlock")
    server = harness.Server(*args, workers=1)
    load_before = load()
    rows = []
    try:
        time.sleep(0.3)
        if far.poll() is not None:
            far_log.seek(0)
            sys.exit("the far side did not start:\n" + far_log.read())
        server.start()
        st, r = server.post("/api/runs", exp)
        assert st == 201, r
        sim = server.wait_status(r["id"], ("completed", "failed", "diverged"), timeout=120)
        assert sim["status"] == "completed", sim
        st, sim_trace = server.get(f"/api/runs/{sim['id']}/trace?channels=x,u,e")
        print(f"# {a.runs} lockstep stage runs of {os.path.relpath(a.experiment, ROOT)} (dt {exp.get('dt')} s, "
              f"{sim_trace['n']} samples), far side {os.path.basename(far_cmd[0])}"
              f"{' ' + far_cmd[1] if not a.far_side else ''}; serve {' '.join(args[2:]) or '(no RT options)'};"
              f" far side {' '.join(far_cmd[6:]) or ''}; stage {os.path.relpath(a.stages, ROOT) if a.stages else 'inline, max_lost ' + str(a.max_lost)}; overrun policy {a.max_consecutive_overruns if a.max_consecutive_overruns is not None else '(server default)'}; {os.cpu_count()} CPUs, kernel {os.uname().release}")
        print(f"# load average before: {load_before}")
        print("| run | status | bit-equal | lost | late | sent | overruns | wake p99 (us) | round trip p50 / p99 / max (us) |")
        print("|---|---|---|---|---|---|---|---|---|")
        stage_exp = dict(exp, backend={"type": "stage", "name": "bench-1"})
        if a.max_consecutive_overruns is not None:
            stage_exp["realtime"] = {"max_consecutive_overruns": a.max_consecutive_overruns}
        for i in range(a.runs):
            st, r = server.post("/api/runs", stage_exp)
            assert st == 201, r
            run = server.wait_status(r["id"], ("completed", "faulted", "failed", "stopped"), timeout=120)
            t = run.get("timing") or {}
            equal = False
            if run["status"] in ("completed", "faulted"):
                cols = run_rows(server, run["id"])
                equal = all(cols[c] == sim_trace["columns"][c] for c in ("x", "u", "e"))
            rt = t.get("round_trip_us", {})
            row = {"run": i + 1, "status": run["status"], "reason": run.get("reason"), "bit_equal": equal,
                   "lost": t.get("lost", 0), "late": t.get("late", 0), "sent": t.get("sent", 0),
                   "overruns": t.get("overruns", 0), "wake_p99_us": t.get("wake_latency_us", {}).get("p99", 0),
                   "rt_p50_us": rt.get("p50", 0), "rt_p99_us": rt.get("p99", 0), "rt_max_us": rt.get("max", 0),
                   "notes": t.get("setup_notes", [])}
            rows.append(row)
            status = row["status"] + (f" ({row['reason']})" if row["reason"] and row["status"] != "completed" else "")
            print(f"| {row['run']} | {status} | {'yes' if equal else 'no'} | {row['lost']} | {row['late']} | "
                  f"{row['sent']} | {row['overruns']} | {row['wake_p99_us']:.1f} | {row['rt_p50_us']:.1f} / "
                  f"{row['rt_p99_us']:.1f} / {row['rt_max_us']:.0f} |", flush=True)
    finally:
        server.cleanup()
        if far.poll() is None:
            far.terminate()
            try:
                far.wait(5)
            except subprocess.TimeoutExpired:
                far.kill()
                far.wait()
        far_log.seek(0)
        far_tail = far_log.read().strip().splitlines()
        far_log.close()
    notes = sorted({n for r in rows for n in r["notes"]})
    lost = sum(r["lost"] for r in rows)
    sent = sum(r["sent"] for r in rows)
    loss_pct = [100.0 * r["lost"] / r["sent"] if r["sent"] else 100.0 for r in rows]
    summary = {"runs": len(rows), "completed": sum(r["status"] == "completed" for r in rows),
               "bit_equal": sum(r["bit_equal"] for r in rows), "lost": lost, "sent": sent,
               "loss_pct_total": 100.0 * lost / sent if sent else None,
               "loss_pct_median": statistics.median(loss_pct) if loss_pct else None,
               "overruns_median": statistics.median(r["overruns"] for r in rows) if rows else None,
               "wake_p99_us_median": statistics.median(r["wake_p99_us"] for r in rows) if rows else None,
               "rt_p99_us_median": statistics.median(r["rt_p99_us"] for r in rows) if rows else None,
               "load_before": load_before, "load_after": load()}
    print(f"# completed {summary['completed']}/{summary['runs']}, bit-equal {summary['bit_equal']}/{summary['runs']}; "
          f"lost {lost} of {sent} replies ({summary['loss_pct_total'] or 0:.4f} %), median per run "
          f"{summary['loss_pct_median'] or 0:.4f} %; median overruns {summary['overruns_median']}, "
          f"median wake-up p99 {summary['wake_p99_us_median'] or 0:.1f} us, median round-trip p99 "
          f"{summary['rt_p99_us_median'] or 0:.1f} us")
    print(f"# load average after: {summary['load_after']}")
    if notes:
        print("# setup notes: " + "; ".join(notes))
    if far_tail:
        print("# far side: " + far_tail[-1])
    if a.json:
        print("JSON " + json.dumps(summary))
    return 0 if summary["completed"] == summary["runs"] == summary["bit_equal"] else 1


if __name__ == "__main__":
    sys.exit(main())
