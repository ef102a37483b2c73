"""Real stages end to end, without hardware: `pealab plantd` emulates the reference stage over
the UDP hardware-in-the-loop link and `pealab serve --stages FILE` drives it.

- lockstep equivalence: a stage run's x, u and e columns equal a simulated run's, bit for bit;
- link loss (plantd killed mid-run): the run ends `faulted` with a reason within a few periods,
  the ramp to safe_u is commanded, the trace up to the fault is stored, the server lives on;
- kill -9 of pealab serve: plantd's watchdog takes its output safe within W ms (+ margin);
- POST /api/estop: the running stage run faults ("emergency stop"), stored as an event;
- a client can never name an address, a device or a limit (400 naming the field);
- one run per stage (409 naming the stage and the run holding it);
- a bad stages file: pealab serve exits 2 naming the field.
"""
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
import unittest

import harness

TOKEN = "stages-test-token-0123456789"
WATCHDOG_MS = 100


sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "hil"))
from hil_procs import FarSide as Plantd, free_udp_port, stage_entry, write_stages, sine  # noqa: E402


def on_stage(exp, name="bench-1"):
    # Overruns are counted, not faulted (the default faults after 10 in a row): these tests are
    # about other things, and a loaded test machine stalls a loop without SCHED_FIFO for tens of ms.
    e = dict(exp)
    e["backend"] = {"type": "stage", "name": name}
    e.setdefault("realtime", {"max_consecutive_overruns": 0})
    return e


class StagesTest(unittest.TestCase):
    def setUp(self):
        self.dir = tempfile.mkdtemp(prefix="pealab-stages-")
        self.port = free_udp_port()
        self.plantd = Plantd(self.port)
        self.addCleanup(self.plantd.stop)
        # bench-eq: the same plantd, but each sample waits up to 0.2 s for its reply (overruns
        # rather than lost samples on a loaded machine), so the lockstep run never skips one.
        self.stages_file = write_stages(self.dir, [stage_entry("bench-1", self.port),
                                                   stage_entry("bench-2", free_udp_port()),
                                                   dict(stage_entry("bench-eq", self.port), reply_timeout=0.2)])
        self.server = harness.Server("--stages", self.stages_file, "--no-mlock", token=TOKEN).start()
        self.addCleanup(self.server.cleanup)

    def start_stage_run(self, exp, name="bench-1"):
        st, r = self.server.post("/api/runs", on_stage(exp, name))
        self.assertEqual(st, 201, r)
        return r["id"]

    def trace(self, run_id, channels="x,u,e"):
        st, t = self.server.get(f"/api/runs/{run_id}/trace?channels={channels}")
        self.assertEqual(st, 200, t)
        return t

    def test_lockstep_run_equals_the_simulation_bit_for_bit(self):
        exp = sine(1.5)
        stage_id = self.start_stage_run(exp, "bench-eq")
        st, r = self.server.post("/api/runs", exp)
        self.assertEqual(st, 201, r)
        sim_id = r["id"]
        stage_run = self.server.wait_status(stage_id, ("completed", "faulted", "failed"), timeout=30)
        sim_run = self.server.wait_status(sim_id, ("completed",), timeout=30)
        self.assertEqual(stage_run["status"], "completed", stage_run)
        self.assertEqual(stage_run["pace"], "realtime")
        self.assertEqual(stage_run["stage"], "bench-eq")
        a, b = self.trace(stage_id, "x,u,e,roll"), self.trace(sim_id)
        # The stage's trace holds the post-roll to safe_u after the run's rows (roll = 1); the
        # hold voltage is within one slew step of safe_u here, so there is no pre-roll (-1).
        roll = a["columns"]["roll"]
        self.assertEqual(roll.count(-1), stage_run["timing"]["pre_roll"])
        self.assertEqual(roll.count(0), 1700)
        self.assertEqual(roll.count(1), stage_run["timing"]["post_roll"])
        self.assertEqual(roll.count(1), 50)  # ramp_time 0.05 s at dt 1 ms
        run_rows = [i for i, r in enumerate(roll) if r == 0]
        self.assertEqual(b["n"], 1700)
        for ch in ("x", "u", "e"):
            # JSON numbers are printed round-trip exact: equal text = equal doubles.
            self.assertEqual([a["columns"][ch][i] for i in run_rows], b["columns"][ch], f"channel {ch} differs")
        # x_true is unknown on hardware.
        st, xt = self.server.get(f"/api/runs/{stage_id}/trace?channels=x_true")
        self.assertTrue(all(v is None for v in xt["columns"]["x_true"]))
        timing = stage_run["timing"]
        for k in ("wake_latency_us", "exec_us", "round_trip_us"):
            self.assertEqual(set(timing[k]), {"p50", "p99", "max"})
            self.assertGreaterEqual(timing[k]["max"], timing[k]["p99"])
        self.assertGreater(timing["round_trip_us"]["p50"], 0)
        self.assertEqual(timing["lost"], 0)
        self.assertGreaterEqual(timing["samples"], 1700)
        self.assertIn("overruns", timing)
        self.assertIsInstance(timing["histogram"]["counts"], list)
        self.assertIsInstance(timing["setup_notes"], list)
        self.assertEqual(timing["ramp"]["u_final"], 0.0)
        self.assertTrue(sim_run["timing"] is None)

    @harness.timing  # asserts a time
    def test_link_loss_faults_ramps_and_stores_the_trace(self):
        run_id = self.start_stage_run(sine(4.0))
        self.server.wait_status(run_id, ("running",))
        time.sleep(0.8)
        self.plantd.kill()
        killed = time.monotonic()
        run = self.server.wait_status(run_id, ("faulted", "completed", "failed"), timeout=10)
        noticed = time.monotonic() - killed
        self.assertEqual(run["status"], "faulted", run)
        self.assertTrue(run["reason"].startswith("link lost"), run["reason"])
        self.assertLess(noticed, 3.0)
        # Faulted within a few periods of the loss: the run did not go on much past the kill.
        self.assertLess(run["samples"], run["total_steps"])
        self.assertLess(run["samples"] * 0.001, 0.2 + 0.8 + 1.5)
        # The last max_lost samples hold the last measurement; the ramp to safe_u was commanded.
        t = self.trace(run_id, "x,roll")
        self.assertEqual(t["n"], run["samples"] + run["timing"]["pre_roll"] + run["timing"]["post_roll"])
        x = [v for v, r in zip(t["columns"]["x"], t["columns"]["roll"]) if r == 0]
        self.assertEqual(len(x), run["samples"])
        self.assertEqual(len(set(x[-5:])), 1)
        self.assertGreaterEqual(run["timing"]["lost"], 5)
        self.assertEqual(run["timing"]["ramp"]["u_final"], 0.0)
        self.assertEqual(run["timing"]["ramp"]["safe_u"], 0.0)
        # The server is alive and the stage free again.
        st, h = self.server.get("/api/health")
        self.assertEqual(st, 200)
        st, s = self.server.get("/api/stages")
        bench = [x for x in s["stages"] if x["name"] == "bench-1"][0]
        self.assertIsNone(bench["run_id"])
        self.assertEqual(bench["link"], "lost")
        self.assertIsNotNone(bench["last_contact"])

    @harness.timing  # asserts a time
    def test_estop_faults_the_running_stage_run(self):
        run_id = self.start_stage_run(sine(5.0))
        self.server.wait_status(run_id, ("running",))
        time.sleep(0.5)
        st, r = self.server.post("/api/estop", auth=False)
        self.assertEqual(st, 401)
        t0 = time.monotonic()
        st, r = self.server.post("/api/estop")
        self.assertEqual(st, 200, r)
        acts = {a["stage"]: a for a in r["stages"]}
        self.assertEqual(acts["bench-1"]["run_id"], run_id)
        self.assertIn("unreachable", acts["bench-2"]["action"])  # nothing listens there
        self.assertEqual(acts["bench-eq"]["action"], "safe_u commanded")  # idle, plantd answers
        run = self.server.wait_status(run_id, ("faulted", "completed", "stopped"), timeout=5)
        self.assertLess(time.monotonic() - t0, 3.0)
        self.assertEqual(run["status"], "faulted")
        self.assertEqual(run["reason"], "emergency stop")
        self.assertIn("estop", [e["kind"] for e in run["events"]])
        self.assertEqual(run["timing"]["ramp"]["u_final"], 0.0)
        st, s = self.server.get("/api/stages")
        self.assertEqual(len(s["estops"]), 1)
        self.assertEqual(s["estops"][0]["stages"][0]["stage"], "bench-1")

    def test_a_client_cannot_name_an_address_device_or_limit(self):
        for field, value in (("address", "10.0.0.9:9750"), ("device", "/dev/comedi0"),
                             ("safety", {"u_max": 100}), ("limits", {"u_max": 100}), ("plant", {}),
                             ("noise_std", 0.1)):
            b = {"type": "stage", "name": "bench-1", field: value}
            st, r = self.server.post("/api/runs", dict(sine(), backend=b))
            self.assertEqual(st, 400, (field, r))
            self.assertEqual(r["field"], "backend." + field)
            self.assertIn("only from the server's stages file", r["error"])
        st, r = self.server.post("/api/runs", on_stage(sine(), "bench-9"))
        self.assertEqual((st, r["field"]), (400, "backend.name"))
        self.assertIn("bench-1, bench-2, bench-eq", r["error"])
        st, r = self.server.post("/api/runs", dict(on_stage(sine()), disturbances=[{"time": 0.5, "amplitude": 1}]))
        self.assertEqual((st, r["field"]), (400, "disturbances"))
        st, r = self.server.post("/api/runs", dict(on_stage(sine()), pace="fast"))
        self.assertEqual((st, r["field"]), (400, "pace"))
        st, r = self.server.post("/api/runs", dict(sine(), realtime={"max_consecutive_overruns": 3}))
        self.assertEqual((st, r["field"]), (400, "realtime"))

    def test_second_run_on_a_busy_stage_is_409(self):
        first = self.start_stage_run(sine(5.0))
        st, r = self.server.post("/api/runs", on_stage(sine(1.0)))
        self.assertEqual(st, 409, r)
        self.assertEqual(r["stage"], "bench-1")
        self.assertEqual(r["run_id"], first)
        self.assertIn("bench-1", r["error"])
        self.assertIn(str(first), r["error"])
        st, s = self.server.get("/api/stages")
        bench = [x for x in s["stages"] if x["name"] == "bench-1"][0]
        self.assertEqual(bench["run_id"], first)
        self.assertEqual(bench["safety"]["u_max"], 10.0)
        self.assertEqual(bench["address"], f"127.0.0.1:{self.port}")
        # Live tuning reaches the real-time loop through its mailbox, and is stored as an event.
        self.server.wait_status(first, ("running",))
        st, r = self.server.request("PATCH", f"/api/runs/{first}/params", {"kp": 0.5})
        self.assertEqual(st, 200, r)
        self.assertEqual(r["applied"], {"kp": 0.5})
        st, r = self.server.request("PATCH", f"/api/runs/{first}/params", {"kp": -5})
        self.assertEqual((st, r["field"]), (400, "kp"))
        # Stop ramps and stores it as stopped with its reason; then the stage is free again.
        st, r = self.server.post(f"/api/runs/{first}/stop")
        self.assertEqual(st, 202)
        run = self.server.wait_status(first, ("stopped",), timeout=5)
        self.assertEqual(run["reason"], "requested")
        params = [e for e in run["events"] if e["kind"] == "param"]
        self.assertEqual([(e["payload"]["name"], e["payload"]["value"]) for e in params], [("kp", 0.5)])
        self.assertEqual(run["timing"]["ramp"]["u_final"], 0.0)
        second = self.start_stage_run(sine(0.3))
        self.assertEqual(self.server.wait_status(second, ("completed",), timeout=10)["status"], "completed")


class ShutdownTest(unittest.TestCase):
    def test_sigterm_ramps_the_stage_and_stores_the_run_stopped_with_its_reason(self):
        d = tempfile.mkdtemp(prefix="pealab-stages-")
        port = free_udp_port()
        plantd = Plantd(port)
        self.addCleanup(plantd.stop)
        stages = write_stages(d, [stage_entry("bench-1", port)])
        server = harness.Server("--stages", stages, "--no-mlock", db_dir=d).start()
        st, r = server.post("/api/runs", on_stage(sine(10.0)))
        self.assertEqual(st, 201, r)
        server.wait_status(r["id"], ("running",))
        time.sleep(0.5)
        self.assertEqual(server.stop(signal.SIGTERM), 0)
        again = harness.Server("--stages", stages, "--no-mlock", db_dir=d).start()
        self.addCleanup(again.cleanup)
        st, run = again.get(f"/api/runs/{r['id']}")
        self.assertEqual(run["status"], "stopped", run)
        self.assertIn("shut down", run["reason"])
        self.assertEqual(run["timing"]["ramp"]["u_final"], 0.0)
        self.assertGreater(run["samples"], 0)


class WatchdogTest(unittest.TestCase):
    @harness.timing  # asserts a time
    def test_kill9_of_the_server_leaves_plantd_safe_within_its_watchdog(self):
        d = tempfile.mkdtemp(prefix="pealab-stages-")
        port = free_udp_port()
        plantd = Plantd(port)
        self.addCleanup(plantd.stop)
        server = harness.Server("--stages", write_stages(d, [stage_entry("bench-1", port)]), "--no-mlock").start()
        self.addCleanup(server.cleanup)
        st, r = server.post("/api/runs", on_stage(sine(10.0)))
        self.assertEqual(st, 201, r)
        server.wait_status(r["id"], ("running",))
        time.sleep(0.5)
        before = len(plantd.lines)
        server.proc.send_signal(signal.SIGKILL)
        killed = time.monotonic()
        server.proc.wait()
        # After the kill, and the watchdog's own line ("watchdog:"), not the listening line.
        t, line = plantd.wait_line(lambda l: "watchdog:" in l and "safe" in l, timeout=5, after=before)
        self.assertIsNotNone(line, "plantd printed no watchdog line: " + "".join(l for _, l in plantd.lines[before:]))
        # Behaviour, not speed: within W plus the margin plantd_test allows a loaded machine.
        self.assertLess((t - killed) * 1000, WATCHDOG_MS + 1500, line)


class StagesFileTest(unittest.TestCase):
    def serve_with(self, content):
        d = tempfile.mkdtemp(prefix="pealab-stages-")
        path = os.path.join(d, "stages.json")
        with open(path, "w") as f:
            f.write(content if isinstance(content, str) else json.dumps(content))
        p = subprocess.run([harness.PEALAB, "serve", "--listen", "127.0.0.1:0", "--db", os.path.join(d, "x.db"),
                            "--stages", path], capture_output=True, timeout=20)
        return p.returncode, p.stderr.decode()

    def test_bad_fields_exit_2_naming_the_field(self):
        good = stage_entry("bench-1", 9750)
        cases = [
            ({"stages": [dict(good, safety=dict(good["safety"], u_max=11))]}, "stages[0].safety.u_max"),
            ({"stages": [dict(good, safety=dict(good["safety"], safe_u=-1))]}, "stages[0].safety.safe_u"),
            ({"stages": [good, dict(good)]}, "stages[1].name: duplicate"),
            ({"stages": [dict(good, colour="red")]}, "stages[0].colour: unknown field"),
            ({"stages": [dict(good, address="nowhere")]}, "stages[0].address"),
            ({"stages": []}, "stages: expected an array"),
            ("{not json", "invalid JSON"),
        ]
        for content, expect in cases:
            rc, err = self.serve_with(content)
            self.assertEqual(rc, 2, err)
            self.assertIn(expect, err)


if __name__ == "__main__":
    unittest.main()
