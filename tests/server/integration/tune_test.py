"""Tuning jobs through the real server (api.md "Tuning jobs"): POST /api/tune runs `pealab tune`'s
search as a job on the worker pool, GET follows its progress and convergence, the result is saved
as a named gain preset equal to the CLI's; stop keeps the best so far; bad fields are 400s naming the
field and the allowed values; POSTs need the token; a restart marks a running job interrupted."""
import json
import subprocess
import time
import unittest

import harness

ENDED = ("completed", "cancelled", "failed", "interrupted")
LONG = {"controller": "pid_dob", "budget": 5000, "seed": 2, "scenarios": ["sine_0.1hz"], "name": "it long"}


def wait_job(s, jid, statuses=ENDED, timeout=90, evaluations=None):
    deadline = time.time() + timeout
    while time.time() < deadline:
        st, got = s.get(f"/api/tune/{jid}")
        assert st == 200, got
        if got["status"] in statuses and (evaluations is None or got["progress"]["evaluations"] >= evaluations):
            return got
        time.sleep(0.05)
    raise AssertionError(f"tuning job {jid} not {statuses}: {got}")


class TuneTest(unittest.TestCase):
    def test_tiny_job_saves_the_cli_preset(self):
        with harness.Server(workers=2) as s:
            st, job = s.post("/api/tune", {"controller": "pid_dob", "budget": 4, "seed": 3, "name": "it pid tuned"})
            self.assertEqual(st, 201, job)
            self.assertEqual(job["scenarios"], ["sine_0.1hz", "sine_1hz", "sine_2hz", "sine_10hz"])
            self.assertEqual(job["stage"], "nominal")
            got = wait_job(s, job["id"])
            self.assertEqual(got["status"], "completed", got)
            self.assertEqual(got["progress"]["evaluations"], 4)
            self.assertEqual(len(got["history"]), 4)
            self.assertTrue(all(a >= b for a, b in zip(got["history"], got["history"][1:])), got["history"])
            self.assertEqual(got["progress"]["best_cost"], got["history"][-1])
            self.assertLessEqual(got["progress"]["best_cost"], got["paper_cost"])
            self.assertTrue(got["preset_saved"])
            # The same search as the CLI: same seed and budget, same gains.
            cli = json.loads(subprocess.run([harness.PEALAB, "tune", "--controller", "pid_dob", "--budget", "4", "--seed", "3",
                                             "--threads", "1"], capture_output=True, text=True, check=True).stdout)
            self.assertEqual(got["params"], cli["params"])
            self.assertEqual(got["progress"]["best_cost"], cli["tuning"]["cost"])
            # Under the default Ms limit, with the result's measured margins (the CLI's preset too).
            self.assertEqual(got["max_ms_db"], 6)
            self.assertEqual(got["objective"], {"step_emax_weight": 0})
            self.assertIsInstance(got["margins"]["ms_db"], float, got["margins"])
            self.assertEqual(got["margins"], cli["margins"])
            self.assertEqual(cli["tuning"]["max_ms_db"], 6)
            self.assertEqual(set(cli["objectives"]), {"sines", "sines_and_step"})
            st, presets = s.get("/api/gain-presets")
            saved = [p for p in presets if p["name"] == "it pid tuned"]
            self.assertEqual(len(saved), 1, presets)
            self.assertEqual(saved[0]["controller"], "pid_dob")
            self.assertEqual(saved[0]["params"], got["params"])
            st, v = s.post("/api/validate", harness.experiment(controller="pid_dob") | {"controller": {"type": "pid_dob", "preset": "it pid tuned"}})
            self.assertTrue(v["ok"], v)
            st, lst = s.get("/api/tune")
            self.assertEqual(st, 200)
            self.assertEqual(lst["jobs"][0]["id"], job["id"])
            self.assertEqual(lst["limits"]["budget"], [2, 5000])
            self.assertEqual(s.get("/api/tune/999")[0], 404)
            self.assertEqual(s.post(f"/api/tune/{job['id']}/stop")[0], 409)

    def test_stop_keeps_the_best_so_far_and_queues_the_next(self):
        with harness.Server(workers=2) as s:
            st, a = s.post("/api/tune", LONG)
            self.assertEqual(st, 201, a)
            st, b = s.post("/api/tune", LONG | {"name": "it queued"})
            self.assertEqual(st, 201, b)
            self.assertEqual(b["status"], "queued")  # one job searches at a time
            for k in range(2):
                self.assertEqual(s.post("/api/tune", LONG | {"name": f"it more {k}"})[0], 201)
            st, full = s.post("/api/tune", LONG | {"name": "it too many"})
            self.assertEqual(st, 409, full)
            self.assertIn("at most 4", full["error"])
            # A queued job is cancelled at once, nothing saved.
            st, r = s.post(f"/api/tune/{b['id']}/stop")
            self.assertEqual((st, r["status"], r["preset_saved"]), (200, "cancelled", False), r)
            # The running one stops after its batch and saves the best so far.
            running = wait_job(s, a["id"], statuses=("running",), evaluations=1)
            self.assertGreater(len(running["history"]), 0)
            st, r = s.post(f"/api/tune/{a['id']}/stop")
            self.assertEqual(st, 202, r)
            self.assertTrue(r["saves_preset"])
            got = wait_job(s, a["id"])
            self.assertEqual(got["status"], "cancelled", got)
            self.assertTrue(got["preset_saved"])
            self.assertLess(got["progress"]["evaluations"], 5000)
            self.assertEqual(len(got["history"]), got["progress"]["evaluations"])
            self.assertIn("it long", [p["name"] for p in s.get("/api/gain-presets")[1]])
            self.assertNotIn("it queued", [p["name"] for p in s.get("/api/gain-presets")[1]])
            # The next queued job starts once the slot is free.
            st, lst = s.get("/api/tune")
            statuses = {j["id"]: j["status"] for j in lst["jobs"]}
            self.assertEqual(statuses[b["id"]], "cancelled")
            self.assertIn("running", statuses.values())

    def test_bad_fields_name_the_field_and_allowed_values(self):
        with harness.Server() as s:
            ok = {"controller": "pid_dob", "budget": 4}
            cases = [
                (ok | {"budget": 100000}, "budget", "budget: 100000 is out of range; allowed [2, 5000]"),
                (ok | {"budget": 1}, "budget", "allowed [2, 5000]"),
                (ok | {"budget": 2.5}, "budget", "integer"),
                ({"controller": "pid_dob"}, "budget", "required"),
                (ok | {"controller": "open_loop"}, "controller", "allowed: "),
                (ok | {"controller": "nope"}, "controller", "pid_dob"),
                (ok | {"scenarios": ["sine_1hz", "sine_3hz"]}, "scenarios[1]", "allowed: "),
                (ok | {"scenarios": []}, "scenarios", "sine_1hz"),
                (ok | {"stage": "wobbly"}, "stage", "nominal"),
                (ok | {"seed": -1}, "seed", "out of range"),
                (ok | {"name": "paper"}, "name", "built-in"),
                (ok | {"name": "a/b"}, "name", "preset name"),
                (ok | {"threads": 8}, "threads", "unknown field"),
                (ok | {"max_ms_db": -1}, "max_ms_db", "[0, 100]"),
                (ok | {"max_ms_db": "6"}, "max_ms_db", "[0, 100]"),
                (ok | {"objective": {"step_emax_weight": -2}}, "objective.step_emax_weight", "[0, 100]"),
                (ok | {"objective": {"weight": 1}}, "objective.weight", "step_emax_weight"),
                (ok | {"objective": 3}, "objective", "step_emax_weight"),
                (ok | {"fixed": {"feedforward": 5}}, "fixed", "out of range"),
                (ok | {"fixed": {"wobble": 1}}, "fixed", "not a parameter"),
                (ok | {"fixed": {"feedforward": "no"}}, "fixed.feedforward", "number"),
            ]
            for body, field, text in cases:
                st, r = s.post("/api/tune", body)
                self.assertEqual(st, 400, (body, r))
                self.assertEqual(r.get("field"), field, (body, r))
                self.assertIn(text, r["error"], (body, r))
            self.assertEqual(s.get("/api/tune")[1]["jobs"], [])

    def test_options_are_kept_with_the_job(self):
        with harness.Server() as s:
            st, job = s.post("/api/tune", {"controller": "pid_dob", "budget": 2, "scenarios": ["sine_10hz"],
                                           "max_ms_db": None, "objective": {"step_emax_weight": 0.5},
                                           "fixed": {"feedforward": 0}, "name": "it options"})
            self.assertEqual(st, 201, job)
            got = wait_job(s, job["id"])
            self.assertEqual(got["status"], "completed", got)
            self.assertEqual((got["max_ms_db"], got["objective"], got["fixed"]),
                             (None, {"step_emax_weight": 0.5}, {"feedforward": 0}))
            self.assertEqual(got["params"]["feedforward"], 0)

    def test_token_guards_the_posts(self):
        with harness.Server(token="s3cret-tune-token-0123") as s:
            st, _ = s.post("/api/tune", {"controller": "pid_dob", "budget": 2}, auth=False)
            self.assertEqual(st, 401)
            st, job = s.post("/api/tune", {"controller": "pid_dob", "budget": 2, "scenarios": ["sine_10hz"]})
            self.assertEqual(st, 201, job)
            self.assertEqual(s.post(f"/api/tune/{job['id']}/stop", auth=False)[0], 401)
            self.assertEqual(wait_job(s, job["id"])["status"], "completed")
            self.assertEqual(s.get("/api/tune")[1]["jobs"][0]["status"], "completed")

    @harness.timing  # asserts a time
    def test_restart_marks_a_running_job_interrupted(self):
        s = harness.Server(workers=2).start()
        try:
            st, a = s.post("/api/tune", LONG)
            st, b = s.post("/api/tune", LONG | {"name": "it waiting"})
            wait_job(s, a["id"], statuses=("running",), evaluations=1)
            time.sleep(1.2)  # progress is written every second
            s.kill9()
            s2 = harness.Server(db_dir=s.dir, workers=2).start()
            try:
                for jid in (a["id"], b["id"]):
                    st, got = s2.get(f"/api/tune/{jid}")
                    self.assertEqual((st, got["status"]), (200, "interrupted"), got)
                    self.assertFalse(got["preset_saved"])
                st, got = s2.get(f"/api/tune/{a['id']}")
                self.assertGreater(got["progress"]["evaluations"], 0, got)  # how far it got is kept
                self.assertEqual(len(got["history"]), got["progress"]["evaluations"])
                self.assertEqual(s2.post(f"/api/tune/{a['id']}/stop")[0], 409)
                # A graceful stop (SIGTERM) ends a running job interrupted too, without a preset.
                st, c = s2.post("/api/tune", LONG | {"name": "it sigterm"})
                wait_job(s2, c["id"], statuses=("running",), evaluations=1)
                t0 = time.time()
                self.assertEqual(s2.stop(), 0)
                self.assertLess(time.time() - t0, 10)
                s3 = harness.Server(db_dir=s.dir, workers=2).start()
                try:
                    st, got = s3.get(f"/api/tune/{c['id']}")
                    self.assertEqual(got["status"], "interrupted", got)
                    self.assertNotIn("it sigterm", [p["name"] for p in s3.get("/api/gain-presets")[1]])
                finally:
                    s3.stop()
            finally:
                s2.stop()
        finally:
            s.cleanup()


if __name__ == "__main__":
    unittest.main()
