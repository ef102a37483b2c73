#!/usr/bin/env python3
"""The real-stage path at everybody's defaults, as a user first runs it: `pealab plantd` with no
flag but its address (lockstep, watchdog 100 ms), `pealab serve --stages` with memory locked (the
server's default: no --no-mlock) and the stages file of the walkthrough
(server/examples/stages/plantd.json, only its address moved to a free port).

The far side's watchdog counts from the begin packet, so everything slow in a run's set-up
(mlockall, which faults in every mapped page; the run's thread and its allocations; the database)
must come before it. Checked on the wire, through the relay (udp_relay.py, rewriting nothing): no
reply of the run carries the watchdog bit, the first command follows the begin well within the
watchdog, and the run equals the simulation of the same config bit for bit. A long run (60 s at
5 kHz: a trace of 300,000 samples, allocated and locked at set-up) is checked the same way.
The one setting that is not the default: overruns are counted, not faulting
(`max_consecutive_overruns` 0), because a shared test machine can stall a loop for ten samples in
a row and that is not what this test is about.
"""
import copy
import json
import os
import sys
import tempfile
import time
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "integration"))
import harness  # noqa: E402
from hil_procs import FarSide, free_udp_port, on_stage  # noqa: E402
from hil_procs import sine as sine_experiment  # noqa: E402
from udp_relay import Relay, BEGIN, COMMAND, REPLY, WATCHDOG_SAFE  # noqa: E402

EXAMPLE = os.path.join(HERE, "..", "..", "..", "server", "examples", "stages", "plantd.json")
WATCHDOG_MS = 100  # plantd's default, printed in its listening line (checked below)
FINAL = ("completed", "faulted", "failed", "stopped", "diverged", "interrupted")


def sine(duration, **over):
    return sine_experiment(duration, realtime={"max_consecutive_overruns": 0}, **over)


class AtTheirDefaults(unittest.TestCase):
    def setUp(self):
        self.dir = tempfile.mkdtemp(prefix="pealab-defaults-")
        self.far = FarSide(free_udp_port(), mode=None, watchdog_ms=None)  # plantd --listen only
        self.addCleanup(self.far.stop)
        self.assertIn(f"watchdog {WATCHDOG_MS} ms", self.far.text())
        self.relay = Relay(self.far.port)
        self.addCleanup(self.relay.stop)
        with open(EXAMPLE) as f:
            stages = json.load(f)
        self.stage = stages["stages"][0]["name"]
        stages = copy.deepcopy(stages)
        stages["stages"][0]["address"] = f"127.0.0.1:{self.relay.port}"
        path = os.path.join(self.dir, "stages.json")
        with open(path, "w") as f:
            json.dump(stages, f)
        self.server = harness.Server("--stages", path).start()  # memory locked: the default
        self.addCleanup(self.server.cleanup)

    def wire(self):
        """(begin time, first command time, replies) of the run on the wire (ns, relay's clock)."""
        recs = self.relay.records()
        commands = [r for r in recs if r["dir"] == "up" and r["type"] == COMMAND]
        self.assertTrue(commands, "no command reached the far side")
        # The run's begin: the last one before its first command (a link may be armed before).
        begins = [r for r in recs if r["dir"] == "up" and r["type"] == BEGIN and r["t_ns"] <= commands[0]["t_ns"]]
        self.assertTrue(begins, "no begin before the first command")
        replies = [r for r in recs if r["dir"] == "down" and r["type"] == REPLY]
        return begins[-1]["t_ns"], commands[0]["t_ns"], replies

    def run_rows(self, run_id):
        """x, u, e of the run's own samples: a stage run's pre- and post-roll rows (channel `roll`
        not 0, where the trace has one) are the ramps from and back to safe_u, not the run."""
        st, t = self.server.get(f"/api/runs/{run_id}/trace?channels=x,u,e")
        self.assertEqual(st, 200, t)
        cols = t["columns"]
        st, r = self.server.get(f"/api/runs/{run_id}/trace?channels=roll")
        if st == 200 and "roll" in r.get("columns", {}):
            keep = [i for i, v in enumerate(r["columns"]["roll"]) if v == 0]
            return {ch: [cols[ch][i] for i in keep] for ch in ("x", "u", "e")}
        return {ch: cols[ch] for ch in ("x", "u", "e")}

    def assert_memory_locked(self, run):
        notes = run["timing"]["setup_notes"]
        refused = [n for n in notes if "mlockall" in n]
        if refused:  # an unprivileged user with a small RLIMIT_MEMLOCK: what this test is about cannot happen
            self.skipTest("the server could not lock its memory here: " + refused[0])

    def assert_far_side_never_tripped(self, begin_ns, first_ns, replies):
        gap_ms = (first_ns - begin_ns) / 1e6
        print(f"begin -> first command {gap_ms:.2f} ms (watchdog {WATCHDOG_MS} ms)", file=sys.stderr)
        tripped = [r for r in replies if r["status"] & WATCHDOG_SAFE]
        self.assertEqual(len(tripped), 0, f"{len(tripped)} replies of the run carry the watchdog bit (first "
                                          f"command {gap_ms:.1f} ms after the begin): {tripped[:3]}")
        self.assertLess(gap_ms, WATCHDOG_MS)

    def test_a_run_with_memory_locked_equals_the_simulation_and_the_far_side_never_trips(self):
        exp = sine(1.5, dt=0.0002)
        st, r = self.server.post("/api/runs", on_stage(exp, self.stage))
        self.assertEqual(st, 201, r)
        stage_run = self.server.wait_status(r["id"], FINAL, timeout=60)
        self.assert_memory_locked(stage_run)
        begin_ns, first_ns, replies = self.wire()
        self.assert_far_side_never_tripped(begin_ns, first_ns, replies)
        self.assertEqual(stage_run["status"], "completed", stage_run)
        self.assertIsNone(stage_run["reason"])
        self.assertEqual(stage_run["timing"]["lost"], 0, stage_run["timing"])

        sim = {k: v for k, v in exp.items() if k != "realtime"}  # a simulated run has no overrun policy
        st, r = self.server.post("/api/runs", sim)
        self.assertEqual(st, 201, r)
        sim_run = self.server.wait_status(r["id"], ("completed",), timeout=60)
        a = self.run_rows(stage_run["id"])
        b = self.run_rows(sim_run["id"])
        self.assertEqual(len(b["x"]), 8500)
        for ch in ("x", "u", "e"):
            # JSON numbers are printed round-trip exact: equal text = equal doubles.
            self.assertEqual(a[ch], b[ch], f"channel {ch} differs from the simulation")
        self.assertEqual(stage_run["metrics"]["e_rms"], sim_run["metrics"]["e_rms"])

    def test_a_long_run_whose_trace_is_allocated_and_locked_at_set_up_starts_in_time(self):
        st, r = self.server.post("/api/runs", on_stage(sine(60.0, dt=0.0002), self.stage))
        self.assertEqual(st, 201, r)
        run_id = r["id"]
        self.server.wait_status(run_id, ("running",) + FINAL, timeout=60)
        time.sleep(0.5)
        st, _ = self.server.post(f"/api/runs/{run_id}/stop")
        self.assertIn(st, (200, 202))
        run = self.server.wait_status(run_id, FINAL, timeout=60)
        self.assert_memory_locked(run)
        begin_ns, first_ns, replies = self.wire()
        self.assert_far_side_never_tripped(begin_ns, first_ns, replies)
        self.assertEqual(run["status"], "stopped", run)
        self.assertEqual(run["timing"]["lost"], 0, run["timing"])


if __name__ == "__main__":
    unittest.main()
