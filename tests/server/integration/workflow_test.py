"""The daily workflow of issue 10 against the real server: scenario tags follow the config,
run diagnostics stored with the metrics, submission warnings, named gain presets (controller.
preset), POST /api/validate, suites listed and deleted whole, the database size in /api/health,
export metadata (CSV comment header, .mat struct), and --web-root found without being given."""
import copy
import os
import subprocess
import sys
import tempfile
import time
import unittest

import harness
from harness import experiment


def ctl_experiment(controller, duration=0.2):
    """experiment() with a whole controller object ({"type", "preset"?, "params"?})."""
    e = experiment(duration)
    e["controller"] = controller
    return e


class WorkflowTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.s = harness.Server(workers=2).start()
        st, presets = cls.s.get("/api/presets")
        assert st == 200
        cls.presets = {p["id"]: p["experiment"] for p in presets}

    @classmethod
    def tearDownClass(cls):
        rc = cls.s.stop()
        cls.s.cleanup()
        assert rc == 0, rc

    def submit(self, body, status=201):
        st, r = self.s.post("/api/runs", body)
        self.assertEqual(st, status, r)
        return r

    # ---- 1. scenario tags follow the config ---------------------------------------------
    def test_edited_paper_scenario_loses_its_tag_with_a_note(self):
        e = copy.deepcopy(self.presets["sine_10hz"])
        e["controller"] = {"type": "open_loop"}
        e["duration"] = 0.5
        e["metrics"] = {"from": 0, "to": 0.5}
        e["reference"]["frequency"] = 5.0
        r = self.submit(e)
        self.assertEqual(r["scenario"], "")
        drop = [w for w in r["warnings"] if w["code"] == "scenario_dropped"]
        self.assertEqual(len(drop), 1, r["warnings"])
        self.assertIn("no longer the paper's sine_10hz", drop[0]["message"])
        self.assertEqual(drop[0]["field"], "duration")  # the first field that departs
        run = self.s.wait_status(r["id"])
        self.assertEqual(run["scenario"], "")
        self.assertEqual(run["config"]["scenario"], "")
        self.assertEqual(run["name"], "sine 10 Hz (edited)", "the preset's title no longer names it")
        notes = [ev for ev in run["events"] if ev["kind"] == "warning" and ev["t"] is None]
        self.assertTrue(any(n["payload"]["code"] == "scenario_dropped" for n in notes), run["events"])
        st, page = self.s.get("/api/runs?scenario=sine_10hz&limit=500")
        self.assertNotIn(r["id"], [x["id"] for x in page["runs"]])

    def test_unedited_scenario_keeps_its_tag_and_untagged_one_gets_it(self):
        e = copy.deepcopy(self.presets["sine_1hz"])
        e["controller"] = {"type": "pid_dob"}  # the controller is free
        r = self.submit(e)
        self.assertEqual(r["scenario"], "sine_1hz")
        self.assertFalse([w for w in r["warnings"] if w["code"].startswith("scenario")])
        e["scenario"] = ""
        r2 = self.submit(e)
        self.assertEqual(r2["scenario"], "sine_1hz")
        self.assertEqual([w["code"] for w in r2["warnings"]], ["scenario_derived"])
        self.assertEqual(self.s.wait_status(r2["id"])["scenario"], "sine_1hz")
        own = self.submit(experiment(0.2, scenario="my_own_tag"))
        self.assertEqual(own["scenario"], "my_own_tag")  # a user's own tag is theirs

    # ---- 3. diagnostics and submission warnings -----------------------------------------
    def test_diagnostics_clean_open_loop_and_saturated_run(self):
        clean = self.s.wait_status(self.submit(experiment(0.5))["id"])
        d = clean["metrics"]["diagnostics"]
        self.assertEqual(d["warnings"], [])
        self.assertEqual(d["dac_rail_fraction"], 0.0)
        self.assertLess(d["du_max"], 0.1)
        self.assertEqual(d["samples"], clean["metrics"]["samples"])
        # 17.5 .. 21.5 um: beyond the stroke and the 20 um sensor: warned at submission, then
        # the open-loop input sits at its 10 V rail.
        r = self.submit(experiment(0.5, reference={"type": "sine", "amplitude": 2.0, "frequency": 1.0, "offset": 19.5}))
        codes = [w["code"] for w in r["warnings"]]
        self.assertIn("stroke", codes)
        self.assertIn("sensor_range", codes)
        run = self.s.wait_status(r["id"])
        self.assertEqual(run["status"], "completed")
        self.assertIn("saturated", run["metrics"]["diagnostics"]["warnings"])
        self.assertGreater(run["metrics"]["diagnostics"]["dac_rail_fraction"], 0.1)
        st, page = self.s.get(f"/api/runs?q=&limit=500")
        summary = next(x for x in page["runs"] if x["id"] == r["id"])
        self.assertIn("saturated", summary["metrics"]["diagnostics"]["warnings"])  # in the list too

    def test_paper_olnn_smc_chatters(self):
        e = copy.deepcopy(self.presets["sine_1hz"])
        e["controller"] = {"type": "olnn_smc"}  # Table 1 gains
        run = self.s.wait_status(self.submit(e)["id"], timeout=60)
        d = run["metrics"]["diagnostics"]
        self.assertIn("chattering", d["warnings"], d)
        self.assertGreater(d["du_max"], d["chatter_threshold"])

    def test_nyquist_warning_and_validate(self):
        body = experiment(0.2, reference={"type": "sine", "amplitude": 1.0, "frequency": 3000.0, "offset": 5.0})
        st, v = self.s.post("/api/validate", body)
        self.assertEqual(st, 200, v)
        self.assertEqual([w["code"] for w in v["warnings"]], ["nyquist"])
        self.assertEqual(v["warnings"][0]["field"], "reference.frequency")
        self.assertIn("2500 Hz", v["warnings"][0]["message"])
        self.assertEqual(v["experiment"]["reference"]["frequency"], 3000.0)
        st, before = self.s.get("/api/runs?limit=1")
        st, bad = self.s.post("/api/validate", experiment(0.2, dt=5))
        self.assertEqual((st, bad["ok"], bad["field"]), (200, False, "dt"))  # a verdict, not a refusal
        self.assertIn("out of range", bad["error"])
        st, after = self.s.get("/api/runs?limit=1")
        self.assertEqual(before["total"], after["total"], "validate queues nothing")

    # ---- 4. named presets ----------------------------------------------------------------
    def test_gain_presets_saved_listed_used_and_deleted(self):
        st, ctl = self.s.get("/api/controllers")
        pid = next(c for c in ctl if c["type"] == "pid_dob")
        name0 = pid["params"][0]["name"]
        name1 = pid["params"][1]["name"]
        v0 = pid["defaults"][name0] * 1.5
        st, p = self.s.post("/api/gain-presets", {"name": "lab pid 1", "controller": "pid_dob", "params": {name0: v0}})
        self.assertEqual(st, 201, p)
        self.assertEqual(p["params"][name0], v0)
        self.assertEqual(len(p["params"]), len(pid["params"]), "stored complete")
        st, p2 = self.s.post("/api/gain-presets", {"name": "lab pid 1", "controller": "pid_dob", "params": {name0: v0}})
        self.assertEqual(st, 200, "saving under the same name replaces")
        st, lst = self.s.get("/api/gain-presets")
        self.assertIn("lab pid 1", [x["name"] for x in lst])
        r = self.submit(ctl_experiment({"type": "pid_dob", "preset": "lab pid 1", "params": {name1: pid["defaults"][name1] * 2}}))
        self.assertEqual(r["preset"], "lab pid 1")
        st, run = self.s.get(f"/api/runs/{r['id']}")
        self.assertEqual(run["config"]["controller"]["params"][name0], v0)
        self.assertEqual(run["config"]["controller"]["params"][name1], pid["defaults"][name1] * 2, "explicit params override")
        self.assertNotIn("preset", run["config"]["controller"])
        # Built-in names resolve too.
        self.submit(ctl_experiment({"type": "pid_dob", "preset": "paper"}))
        for body, field in [
            (ctl_experiment({"type": "pid_dob", "preset": "nope"}), "controller.preset"),
            (ctl_experiment({"type": "asmc", "preset": "lab pid 1"}), "controller.preset"),
        ]:
            st, err = self.s.post("/api/runs", body)
            self.assertEqual((st, err.get("field")), (400, field), err)
        for bad, field in [({"name": "a/b", "controller": "pid_dob"}, "name"), ({"name": "tuned", "controller": "pid_dob"}, "name"),
                           ({"name": "x", "controller": "nope"}, "controller"),
                           ({"name": "x", "controller": "pid_dob", "params": {"zz": 1}}, "params.zz")]:
            st, err = self.s.post("/api/gain-presets", bad)
            self.assertEqual((st, err.get("field")), (400, field), (bad, err))
        st, _, _ = self.s.request("DELETE", "/api/gain-presets/lab%20pid%201", raw=True)
        self.assertEqual(st, 204)
        st, _ = self.s.request("DELETE", "/api/gain-presets/lab%20pid%201")
        self.assertEqual(st, 404)

    # ---- 7. database size, suites deleted whole ------------------------------------------
    def test_health_db_bytes(self):
        st, h = self.s.get("/api/health")
        self.assertEqual(st, 200)
        self.assertGreater(h["storage"]["db_bytes"] + h["storage"]["wal_bytes"], 4096)  # the header shows their sum

    def test_delete_suite_refused_while_active_then_removes_every_run(self):
        st, suite = self.s.post("/api/suites/paper", {"gains": "paper"})
        self.assertEqual(st, 201, suite)
        st, lst = self.s.get("/api/suites")
        mine = next(x for x in lst if x["id"] == suite["id"])
        self.assertEqual(mine["runs"], suite["total"])
        st, err = self.s.request("DELETE", f"/api/suites/{suite['id']}")
        self.assertEqual(st, 409, err)
        for rid in suite["run_ids"]:
            self.s.post(f"/api/runs/{rid}/stop")
        for rid in suite["run_ids"]:
            self.s.wait_status(rid, timeout=60)
        st, page = self.s.get(f"/api/runs?suite={suite['id']}&limit=500")
        self.assertEqual(page["total"], suite["total"], "the Runs list filters by suite")
        st, _, _ = self.s.request("DELETE", f"/api/suites/{suite['id']}", raw=True)
        self.assertEqual(st, 204)
        st, _ = self.s.get(f"/api/suites/{suite['id']}")
        self.assertEqual(st, 404)
        for rid in suite["run_ids"][:3]:
            self.assertEqual(self.s.get(f"/api/runs/{rid}")[0], 404)
        self.assertEqual(self.s.request("DELETE", f"/api/suites/{suite['id']}")[0], 404)

    # ---- rough edges: exports carry metadata ---------------------------------------------
    def test_exports_carry_run_config_units_metrics(self):
        run = self.s.wait_status(self.submit(experiment(0.2, name="export me"))["id"])
        st, body, _ = self.s.request("GET", f"/api/runs/{run['id']}/trace?format=csv&channels=x,u", raw=True)
        lines = body.decode().splitlines()
        self.assertEqual(lines[0], f"# pealab run {run['id']}")
        self.assertEqual(lines[1], "# name: export me")
        self.assertEqual(lines[2], "# units: t=s x=um u=V")
        self.assertTrue(lines[3].startswith("# config: {"))
        self.assertIn('"e_rms"', lines[4])
        self.assertEqual(lines[5], "t,x,u")
        st, body, _ = self.s.request("GET", f"/api/runs/{run['id']}/trace?format=mat&channels=x", raw=True)
        self.assertEqual(st, 200)
        for token in (b"pealab", b"run_id", b"units", b"config_json", b"e_rms"):
            self.assertIn(token, body)
        st, bare, _ = self.s.request("GET", f"/api/runs/{run['id']}/trace?format=csv&channels=x&meta=false", raw=True)
        self.assertTrue(bare.startswith(b"t,x\n"))


class WebRootTest(unittest.TestCase):
    """--web-root defaults to the dashboard found from the binary, from any working directory."""

    def start(self, cwd, extra):
        d = tempfile.mkdtemp(prefix="pealab-webroot-")
        proc = subprocess.Popen([harness.PEALAB, "serve", "--listen", "127.0.0.1:0", "--db", os.path.join(d, "x.db")] + extra,
                                cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
        harness._started.add(proc)
        lines = []
        deadline = time.time() + 20
        port = None
        while time.time() < deadline:
            line = proc.stdout.readline().decode()
            if not line:
                break
            lines.append(line)
            if "listening on http://127.0.0.1:" in line:
                port = int(line.rsplit(":", 1)[1])
                break
        return proc, port, "".join(lines)

    def get(self, port, path):
        import http.client
        c = http.client.HTTPConnection("127.0.0.1", port, timeout=10)
        c.request("GET", path)
        r = c.getresponse()
        body = r.read()
        c.close()
        return r.status, body

    def test_default_found_from_another_directory(self):
        proc, port, out = self.start(tempfile.gettempdir(), [])
        try:
            self.assertIsNotNone(port, out)
            st, body = self.get(port, "/")
            self.assertEqual(st, 200)
            self.assertIn(b"pealab", body)
            self.assertNotIn("web-root not found", out)
        finally:
            proc.terminate()
            proc.wait(10)

    def test_missing_web_root_is_warned_at_start(self):
        proc, port, out = self.start(tempfile.gettempdir(), ["--web-root", "/nonexistent-pealab-web"])
        try:
            self.assertIsNotNone(port, out)
            self.assertIn("holds no index.html", out)
        finally:
            proc.terminate()
            proc.wait(10)


if __name__ == "__main__":
    unittest.main()
