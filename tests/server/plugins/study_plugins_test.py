"""Studies never hide a failure: points whose controller plugin throws (in step, or in reset) end
`failed` with the plugin's own message, stored as failed runs; a study with failed points ends
`completed_with_failures` with counts and the first reasons, one whose points all failed ends
`failed`; a tuning job whose plugin throws fails with the plugin's message, not a poor score."""
import os
import shutil
import sys
import tempfile
import time
import unittest

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "integration"))
import harness  # noqa: E402

PLUGINS = {os.path.basename(p).replace("test_plugin_", "").replace(".so", ""): p
           for p in os.environ["PEALAB_TEST_PLUGINS"].split(",")}
BASE = {"name": "p", "duration": 0.2, "settle": 0.0, "dt": 0.0002,
        "reference": {"type": "sine", "amplitude": 1.0, "frequency": 1.0, "offset": 5.0},
        "controller": {"type": "pid_dob", "params": {}}}


def wait_done(s, sid, timeout=120):
    deadline = time.time() + timeout
    while time.time() < deadline:
        st, got = s.get(f"/api/studies/{sid}")
        assert st == 200, got
        if got["status"] not in ("running", "stopping"):
            return got
        time.sleep(0.1)
    raise AssertionError("study did not finish")


class StudyPluginFailures(unittest.TestCase):
    def setUp(self):
        self.dir = tempfile.mkdtemp(prefix="pealab-study-plugins-")
        self.addCleanup(shutil.rmtree, self.dir, True)
        for k in ("throws", "throw_reset"):
            shutil.copy(PLUGINS[k], self.dir)

    def test_failed_points_are_stored_with_the_plugins_message_and_counted(self):
        with harness.Server(extra=["--plugins", self.dir]) as s:
            spec = {"name": "with failures", "base": BASE, "keep_traces": 0,
                    "grid": {"controller.type": ["pid_dob", "test_throws", "test_throw_reset"]}}
            st, created = s.post("/api/studies", spec)
            self.assertEqual(st, 201, created)
            got = wait_done(s, created["id"])
            self.assertEqual(got["status"], "completed_with_failures", got)
            self.assertEqual(got["counts"], {"completed": 1, "failed": 2, "missing": 0})
            self.assertIn("2 of 3 points failed", got["error"])
            self.assertEqual(len(got["runs"]), 3)
            ok, step, reset = got["runs"]
            self.assertEqual(ok["status"], "completed")
            self.assertEqual(step["status"], "failed")
            self.assertIn("threw in step: step 101 throws on purpose", step["reason"])
            self.assertNotIn("not finite", step["reason"])  # the plugin's words, not a divergence
            self.assertIsNone(step["metrics"])
            self.assertEqual(reset["status"], "failed")
            self.assertIn("threw in reset: reset refuses on purpose", reset["reason"])
            # Each failed point is an ordinary stored run saying why.
            for e in (step, reset):
                st, run = s.get(f"/api/runs/{e['run_id']}")
                self.assertEqual((st, run["status"]), (200, "failed"))
                self.assertEqual(run["error"], e["reason"])

    def test_a_study_whose_points_all_fail_is_failed(self):
        with harness.Server(extra=["--plugins", self.dir]) as s:
            spec = {"name": "all fail", "base": dict(BASE, controller={"type": "test_throw_reset", "params": {}}),
                    "keep_traces": 2, "grid": {"seed": [1, 2, 3]}}
            st, created = s.post("/api/studies", spec)
            self.assertEqual(st, 201, created)
            got = wait_done(s, created["id"])
            self.assertEqual(got["status"], "failed", got)
            self.assertEqual(got["counts"], {"failed": 3, "missing": 0})
            self.assertIn("3 of 3 points failed", got["error"])
            self.assertIn("reset refuses on purpose", got["error"])
            self.assertFalse([e for e in got["runs"] if e["trace"]])  # nothing to re-run with a trace


class TuneJobPluginFailure(unittest.TestCase):
    def test_a_tuning_job_whose_plugin_throws_fails_with_the_plugins_message(self):
        d = tempfile.mkdtemp(prefix="pealab-tune-plugins-")
        self.addCleanup(shutil.rmtree, d, True)
        shutil.copy(PLUGINS["throws"], d)
        with harness.Server(extra=["--plugins", d]) as s:
            st, job = s.post("/api/tune", {"controller": "test_throws", "budget": 4, "seed": 1,
                                           "scenarios": ["sine_1hz"], "name": "never saved"})
            self.assertEqual(st, 201, job)
            deadline = time.time() + 120
            while time.time() < deadline:
                st, got = s.get(f"/api/tune/{job['id']}")
                if got["status"] not in ("queued", "running"):
                    break
                time.sleep(0.1)
            self.assertEqual(got["status"], "failed", got)
            self.assertIn("threw in step: step 101 throws on purpose", got["error"])
            self.assertFalse(got["preset_saved"])
            self.assertNotIn("never saved", [p["name"] for p in s.get("/api/gain-presets")[1]])


if __name__ == "__main__":
    unittest.main()
