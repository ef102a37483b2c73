#!/usr/bin/env python3
"""`pealab run` as a user scripts it: JSON out, CSV traces, exit status 2 on a bad config."""
import csv
import json
import os
import subprocess
import sys
import tempfile
import unittest

PEALAB = sys.argv.pop(1) if len(sys.argv) > 1 else "build/pealab"

CONFIG = {
    "name": "sine 10 Hz", "duration": 1.0, "settle": 0.2, "dt": 0.0002, "seed": 1,
    "backend": {"type": "sim", "plant": {}, "noise_std": 0.0, "quantize": True},
    "reference": {"type": "sine", "amplitude": 2.0, "frequency": 10.0, "offset": 5.0},
    "disturbances": [{"type": "step", "time": 0.5, "amplitude": 1.0}],
    "controller": {"type": "open_loop", "params": {}},
    "metrics": {"from": 0.0, "to": 1.0},
}


def run(*args, stdin=None):
    return subprocess.run([PEALAB, *args], input=stdin, capture_output=True, text=True, timeout=60)


class RunCommand(unittest.TestCase):
    def setUp(self):
        self.dir = tempfile.TemporaryDirectory()
        self.cfg = os.path.join(self.dir.name, "cfg.json")
        with open(self.cfg, "w") as f:
            json.dump(CONFIG, f)

    def tearDown(self):
        self.dir.cleanup()

    def test_prints_one_json_object(self):
        r = run("run", self.cfg)
        self.assertEqual(r.returncode, 0, r.stderr)
        out = json.loads(r.stdout)
        self.assertEqual(out["status"], "completed")
        self.assertEqual(out["steps"], 6000)
        for k in ("e_rl", "e_rms", "e_max", "u_rms", "du_max"):
            self.assertIn(k, out["metrics"])
        self.assertGreater(out["metrics"]["e_rms"], 0.1)  # open loop at 10 Hz lags
        self.assertEqual(out["metrics"]["diagnostics"]["warnings"], [])  # as the server stores them

    def test_trace_csv_has_header_and_every_sample(self):
        trace = os.path.join(self.dir.name, "t.csv")
        r = run("run", self.cfg, "--trace", trace)
        self.assertEqual(r.returncode, 0, r.stderr)
        with open(trace) as f:
            rows = list(csv.reader(f))
        self.assertEqual(rows[0][:7], ["t", "xd", "x", "x_true", "u", "e", "d"])
        self.assertEqual(len(rows) - 1, 6000)
        t = [float(r[0]) for r in rows[1:]]
        self.assertAlmostEqual(t[0], -0.2)
        self.assertTrue(all(b > a for a, b in zip(t, t[1:])))

    def test_config_from_stdin(self):
        r = run("run", "-", stdin=json.dumps(CONFIG))
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertEqual(json.loads(r.stdout)["status"], "completed")

    def test_bad_config_exits_2_and_names_the_field(self):
        bad = dict(CONFIG, reference=dict(CONFIG["reference"], frequency=-1))
        r = run("run", "-", stdin=json.dumps(bad))
        self.assertEqual(r.returncode, 2)
        self.assertIn("reference.frequency", r.stderr)
        self.assertEqual(r.stdout, "")

    def test_unknown_field_and_missing_file_exit_2(self):
        r = run("run", "-", stdin=json.dumps(dict(CONFIG, colour="red")))
        self.assertEqual(r.returncode, 2)
        self.assertIn("colour", r.stderr)
        r = run("run", os.path.join(self.dir.name, "nope.json"))
        self.assertEqual(r.returncode, 2)
        r = run("run", "-", stdin="{not json")
        self.assertEqual(r.returncode, 2)
        self.assertIn("invalid JSON", r.stderr)

    def test_diverged_run_reports_status_and_reason(self):
        bad = dict(CONFIG, limits={"max_abs_x": 4.0})
        r = run("run", "-", stdin=json.dumps(bad))
        self.assertEqual(r.returncode, 0, r.stderr)
        out = json.loads(r.stdout)
        self.assertEqual(out["status"], "diverged")
        self.assertIn("max_abs_x", out["reason"])

    def test_help_for_every_subcommand(self):
        r = run("--help")
        self.assertEqual(r.returncode, 0)
        for sub in ("run", "serve"):
            self.assertIn(sub, r.stdout)
            h = run(sub, "--help")
            self.assertEqual(h.returncode, 0, sub)


if __name__ == "__main__":
    unittest.main(verbosity=2)
