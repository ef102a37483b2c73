"""Studies through the real server: POST /api/studies runs the points on the worker pool, stored as
one group (metrics only, traces kept for the best and worst few); GET lists status, progress and the
same runs as `pealab study --json`; stop ends a study early; bad specs are 400s naming the path;
a study on a configured stage is refused exactly as `pealab study` refuses it; axes run in the
order written; DELETE removes an ended study with its runs."""
import json
import subprocess
import tempfile
import os
import time
import unittest

import harness

BASE = {"duration": 0.4, "settle": 0.1, "reference": {"type": "sine", "amplitude": 2.0, "frequency": 1.0, "offset": 5.0},
        "controller": {"type": "pid_dob", "params": {}}}
SPEC = {"name": "it grid", "base": BASE, "keep_traces": 1,
        "grid": {"reference.frequency": [1.0, 5.0, 20.0], "controller.type": ["pid_dob", "asmc"]}}


def wait_done(s, sid, timeout=90):
    deadline = time.time() + timeout
    while time.time() < deadline:
        st, got = s.get(f"/api/studies/{sid}")
        assert st == 200, got
        if got["status"] not in ("running", "stopping"):
            return got
        assert 0.0 <= got["progress"] <= 1.0
        time.sleep(0.1)
    raise AssertionError("study did not finish")


class StudyTest(unittest.TestCase):
    def test_study_runs_as_a_stored_group_equal_to_the_cli(self):
        with harness.Server(workers=2) as s:
            st, r = s.post("/api/studies", {"base": BASE, "grid": {"reference.frequency": [1, 20000]}})
            self.assertEqual(st, 400, r)
            self.assertEqual(r["field"], "reference.frequency")
            self.assertIn("point 1", r["error"])
            st, r = s.post("/api/studies", {"base": BASE, "grid": {"reference.frequency": {"logspace": [0, 1]}}})
            self.assertEqual(st, 400, r)
            self.assertIn('grid["reference.frequency"].logspace', r["field"])
            self.assertEqual(s.get("/api/studies/999")[0], 404)

            st, created = s.post("/api/studies", SPEC)
            self.assertEqual(st, 201, created)
            self.assertEqual(created["points"], 6)
            got = wait_done(s, created["id"])
            self.assertEqual(got["status"], "completed")
            self.assertEqual(got["progress"], 1.0)
            self.assertEqual(len(got["runs"]), 6)
            # The same runs list as the CLI, point for point and bit for bit.
            with tempfile.TemporaryDirectory() as d:
                p = os.path.join(d, "spec.json")
                with open(p, "w") as f:
                    json.dump(SPEC, f)
                cli = json.loads(subprocess.run([harness.PEALAB, "study", p, "--json"], capture_output=True, text=True,
                                                check=True).stdout)
            strip = lambda runs: [{k: e[k] for k in ("index", "point", "status", "metrics")} for e in runs]
            # Traced re-runs of the best and worst point are queued at the end: wait for them.
            deadline = time.time() + 60
            while time.time() < deadline and any(e["status"] in ("queued", "running") for e in got["runs"]):
                time.sleep(0.1)
                got = s.get(f"/api/studies/{created['id']}")[1]
            self.assertEqual(json.dumps(strip(got["runs"])), json.dumps(strip(cli["runs"])))
            traced = [e for e in got["runs"] if e["trace"]]
            self.assertEqual(len(traced), 2, got["runs"])  # best and worst (keep_traces 1)
            by_rms = sorted(got["runs"], key=lambda e: e["metrics"]["e_rms"])
            self.assertEqual({e["index"] for e in traced}, {by_rms[0]["index"], by_rms[-1]["index"]})
            # Each point links to an ordinary run; traced ones have channels.
            st, run = s.get(f"/api/runs/{traced[0]['run_id']}")
            self.assertEqual(st, 200, run)
            st, tr = s.get(f"/api/runs/{traced[0]['run_id']}/trace?channels=t,x")
            self.assertEqual(st, 200, tr)
            # Any other point can be re-run with its trace.
            other = next(e for e in got["runs"] if not e["trace"])
            st, rr = s.post(f"/api/studies/{created['id']}/runs/{other['index']}/rerun", {})
            self.assertEqual(st, 202, rr)
            st, r = s.post(f"/api/studies/{created['id']}/runs/99/rerun", {})
            self.assertEqual(st, 404)
            st, r = s.post(f"/api/studies/{created['id']}/stop", {})
            self.assertEqual(st, 409)
            st, lst = s.get("/api/studies")
            self.assertEqual(lst["studies"][0]["id"], created["id"])

    def test_stop_skips_the_points_not_started(self):
        with harness.Server(workers=1) as s:
            # 2,000 points of 2.1 s each: minutes of work, so the stop always lands mid-study, on
            # a fast idle machine as on a loaded one (200 points once ended before a 0.3 s sleep).
            spec = {"name": "long", "base": dict(BASE, duration=2.0), "keep_traces": 0,
                    "grid": {"seed": {"linspace": [1, 2000, 2000]}}}
            st, created = s.post("/api/studies", spec)
            self.assertEqual(st, 201, created)
            deadline = time.time() + 30
            while time.time() < deadline:  # stop once the first points are in
                if s.get(f"/api/studies/{created['id']}")[1]["progress"] > 0:
                    break
                time.sleep(0.02)
            st, r = s.post(f"/api/studies/{created['id']}/stop", {})
            self.assertEqual(st, 202, r)
            got = wait_done(s, created["id"])
            self.assertEqual(got["status"], "stopped", got.get("error"))
            self.assertGreater(len(got["runs"]), 0)
            self.assertLess(len(got["runs"]), 2000)


    def test_a_study_on_a_configured_stage_is_refused_as_the_cli_refuses_it(self):
        d = tempfile.mkdtemp(prefix="pealab-study-stage-")
        stages = os.path.join(d, "stages.json")
        with open(stages, "w") as f:  # nothing listens there: the study must never get as far as the link
            json.dump({"stages": [{"name": "bench-1", "backend": "udp", "address": "127.0.0.1:9",
                                   "safety": {"u_min": 0.0, "u_max": 10.0, "max_slew": 1e6, "x_min": -1.0,
                                              "x_max": 16.0, "safe_u": 0.0, "ramp_time": 0.05}}]}, f)
        on_stage = dict(BASE, backend={"type": "stage", "name": "bench-1"})
        specs = [({"name": "on a stage", "base": on_stage, "grid": {"seed": [1, 2, 3]}}, "base.backend.type"),
                 ({"name": "to a stage", "base": BASE, "grid": {"backend.type": ["sim", "stage"]}}, "backend.type")]
        with harness.Server("--stages", stages, "--no-mlock", token="study-stage-token-0123456789") as s:
            for spec, field in specs:
                st, r = s.post("/api/studies", spec)
                self.assertEqual(st, 400, r)
                self.assertEqual(r["field"], field)
                cli = subprocess.run([harness.PEALAB, "study", "-", "--json"], input=json.dumps(spec),
                                     capture_output=True, text=True)
                self.assertEqual(cli.returncode, 2)
                self.assertIn(r["error"].split(": ", 1)[-1], cli.stderr)  # the one check, the same words
            self.assertEqual(s.get("/api/studies")[1]["studies"], [])
            self.assertEqual(s.get("/api/runs")[1]["runs"], [])

    def test_axes_run_in_the_order_written_and_an_ended_study_can_be_deleted(self):
        with harness.Server(workers=1) as s:
            # Sent as text with the axes in this order (json.dumps keeps a dict's order).
            spec = {"name": "ordered", "base": BASE, "keep_traces": 0,
                    "grid": {"seed": [1, 2], "controller.type": ["pid_dob", "asmc"]}}
            st, created = s.post("/api/studies", spec)
            self.assertEqual(st, 201, created)
            got = wait_done(s, created["id"])
            self.assertEqual(got["status"], "completed", got)
            self.assertEqual(got["axes"], ["seed", "controller.type"])
            self.assertEqual([(e["point"]["seed"], e["point"]["controller.type"]) for e in got["runs"]],
                             [(1, "pid_dob"), (1, "asmc"), (2, "pid_dob"), (2, "asmc")])
            self.assertEqual(got["counts"], {"completed": 4, "missing": 0})
            st, body = s.request("DELETE", f"/api/studies/{created['id']}")
            self.assertEqual(st, 204, body)
            self.assertEqual(s.get(f"/api/studies/{created['id']}")[0], 404)
            for e in got["runs"]:
                self.assertEqual(s.get(f"/api/runs/{e['run_id']}")[0], 404)
            self.assertEqual(s.request("DELETE", f"/api/studies/{created['id']}")[0], 404)
            # A running study (200 points on one worker) is not deleted: stop it first.
            st, long = s.post("/api/studies", {"name": "long", "base": BASE, "keep_traces": 0,
                                               "grid": {"seed": {"linspace": [1, 200, 200]}}})
            self.assertEqual(st, 201, long)
            st, body = s.request("DELETE", f"/api/studies/{long['id']}")
            self.assertEqual(st, 409, body)
            self.assertIn("stop it", body["error"])
            self.assertEqual(s.post(f"/api/studies/{long['id']}/stop", {})[0], 202)
            self.assertEqual(wait_done(s, long["id"])["status"], "stopped")
            st, body = s.request("DELETE", f"/api/studies/{long['id']}")
            self.assertEqual(st, 204, body)


class FrfTest(unittest.TestCase):
    def finished_run(self, s, cfg):
        st, run = s.post("/api/runs", cfg)
        self.assertEqual(st, 201, run)
        deadline = time.time() + 60
        while time.time() < deadline and s.get(f"/api/runs/{run['id']}")[1]["status"] in ("queued", "running"):
            time.sleep(0.1)
        return run

    def test_frequency_response_of_a_multisine_run(self):
        with harness.Server(workers=1) as s:
            tones = [{"amplitude": 0.05, "frequency": 5000.0 * m / 4096} for m in range(1, 40, 2)]
            cfg = {"duration": 4.0, "settle": 0.5, "reference": {"type": "multisine", "offset": 5.0, "tones": tones},
                   "controller": {"type": "pid_dob", "params": {}}}
            run = self.finished_run(s, cfg)
            st, r = s.get(f"/api/runs/{run['id']}/frf?input=xd&output=x&from=0.5")
            self.assertEqual(st, 200, r)
            for k in ("f", "mag_db", "phase_deg", "coherence"):
                self.assertEqual(len(r[k]), len(r["f"]))
            self.assertGreater(len(r["f"]), 100)
            # At the first tone (1.22 Hz) the loop tracks: |T| ~ 0 dB, coherence ~ 1.
            i = min(range(len(r["f"])), key=lambda j: abs(r["f"][j] - 5000.0 / 4096))
            self.assertAlmostEqual(r["mag_db"][i], 0.0, delta=1.0)
            self.assertGreater(r["coherence"][i], 0.99)
            st, e = s.get(f"/api/runs/{run['id']}/frf?input=nope&output=x")
            self.assertEqual((st, e.get("field")), (400, "input"))
            st, e = s.get(f"/api/runs/{run['id']}/frf?segment=100")
            self.assertEqual((st, e.get("field")), (400, "segment"))
            self.assertEqual(s.get("/api/runs/999/frf")[0], 404)

    def test_a_chirp_is_analysed_with_segments_its_sweep_fills(self):
        # 2-60 Hz in 5 s at 5 kHz: 11.6 Hz/s, so the automatic segment is 1024 samples (0.2 s, where
        # the sweep moves less than one 4.9 Hz bin); a quarter of the record (4096) would give each
        # bin one to three averages and no valid bin.
        with harness.Server(workers=1) as s:
            cfg = {"duration": 5.0, "settle": 0.5, "dt": 0.0002, "controller": {"type": "pid_dob", "params": {}},
                   "reference": {"type": "chirp", "amplitude": 1, "offset": 5, "f0": 2, "f1": 60, "sweep_time": 5}}
            run = self.finished_run(s, cfg)
            st, r = s.get(f"/api/runs/{run['id']}/frf")
            self.assertEqual(st, 200, r)
            self.assertEqual(r["segment"], 1024)
            band = [i for i, f in enumerate(r["f"]) if 2 + 2 * 4.9 <= f <= 60 - 2 * 4.9]
            self.assertGreaterEqual(len(band), 8)
            for i in band:
                self.assertGreaterEqual(r["averages"][i], 4, r["f"][i])
                self.assertTrue(r["valid"][i], r["f"][i])
            st, wide = s.get(f"/api/runs/{run['id']}/frf?segment=4096")
            self.assertEqual((st, wide["segment"]), (200, 4096), "an explicit segment is kept")
            self.assertFalse(any(v and 2 < f < 60 for f, v in zip(wide["f"], wide["valid"])), "one sweep in 4096-sample segments")


if __name__ == "__main__":
    unittest.main()
