#!/usr/bin/env python3
"""`pealab study`: grid and Monte-Carlo points, metrics equal to `pealab run`, clear errors, and the
sharded path (plan -> run-shard as separate processes -> merge into the run store) equal to the
one-machine run bit for bit, with missing or repeated shards reported."""
import copy
import json
import os
import shutil
import sqlite3
import subprocess
import sys
import tempfile
import unittest

PEALAB = sys.argv.pop(1) if len(sys.argv) > 1 else "build/pealab"

BASE = {
    "name": "study base", "duration": 0.6, "settle": 0.1, "dt": 0.0002, "seed": 1,
    "reference": {"type": "sine", "amplitude": 2.0, "frequency": 1.0, "offset": 5.0},
    "controller": {"type": "pid_dob", "params": {}},
    "metrics": {"from": 0.1, "to": 0.6},
}
GRID = {"name": "grid", "base": BASE,
        "grid": {"reference.frequency": {"logspace": [0, 1, 3]},
                 "controller.type": ["pid_dob", "asmc"],
                 "backend.plant.k": [25000.0, 30000.0]}}
MC = {"name": "mc", "base": BASE, "samples": 7, "seed": 42,
      "vary": {"backend.plant.k": {"relative": 0.2}, "backend.noise_std": {"uniform": [0.0, 0.01]},
               "controller.params.kp": {"normal": [0.5, 0.05]}, "seed": {"uniform": [0, 1000]}}}


def run(*args, stdin=None, timeout=300):
    return subprocess.run([PEALAB, *args], input=stdin, capture_output=True, text=True, timeout=timeout)


def set_path(doc, path, value):
    keys = path.split(".")
    for k in keys[:-1]:
        doc = doc.setdefault(k, {})
    doc[keys[-1]] = value


class StudyCommand(unittest.TestCase):
    def setUp(self):
        self.dir = tempfile.TemporaryDirectory()

    def tearDown(self):
        self.dir.cleanup()

    def write(self, name, doc):
        p = os.path.join(self.dir.name, name)
        with open(p, "w") as f:
            json.dump(doc, f)
        return p

    def study(self, spec, *extra):
        r = run("study", self.write("spec.json", spec), "--json", *extra)
        self.assertEqual(r.returncode, 0, r.stderr)
        return json.loads(r.stdout)

    def test_grid_points_are_the_product_of_the_axes(self):
        out = self.study(GRID)
        self.assertEqual(out["points"], 12)
        self.assertEqual(len(out["runs"]), 12)
        points = [r["point"] for r in out["runs"]]
        self.assertEqual(len({json.dumps(p, sort_keys=True) for p in points}), 12)
        self.assertEqual(sorted({p["reference.frequency"] for p in points}), [1.0, 10 ** 0.5, 10.0])
        self.assertEqual({p["controller.type"] for p in points}, {"pid_dob", "asmc"})
        for i, r in enumerate(out["runs"]):
            self.assertEqual(r["index"], i)
            self.assertEqual(r["status"], "completed")
            self.assertGreater(r["metrics"]["e_rms"], 0.0)

    def test_point_metrics_equal_pealab_run_on_the_same_config(self):
        out = self.study(GRID)
        for r in out["runs"][::5] + out["runs"][-1:]:
            cfg = copy.deepcopy(BASE)
            for path, value in r["point"].items():
                set_path(cfg, path, value)
            single = run("run", self.write("point.json", cfg))
            self.assertEqual(single.returncode, 0, single.stderr)
            self.assertEqual(json.loads(single.stdout)["metrics"], r["metrics"], r["point"])

    def test_monte_carlo_is_deterministic_and_within_its_distributions(self):
        a = self.study(MC)
        b = self.study(MC, "--threads", "1")
        self.assertEqual(a["runs"], b["runs"])  # the thread count never changes a result
        ks = [r["point"]["backend.plant.k"] for r in a["runs"]]
        self.assertEqual(len(set(ks)), 7)
        for r in a["runs"]:
            p = r["point"]
            self.assertIsInstance(p["seed"], int)
            self.assertTrue(0 <= p["seed"] <= 1000)
            self.assertTrue(0.0 <= p["backend.noise_std"] <= 0.01)
        other = copy.deepcopy(MC)
        other["seed"] = 43
        self.assertNotEqual(self.study(other)["runs"][0]["point"], a["runs"][0]["point"])
        rel = self.study({"base": BASE, "samples": 50, "seed": 1, "vary": {"reference.amplitude": {"relative": 0.1}}})
        amps = [r["point"]["reference.amplitude"] for r in rel["runs"]]
        self.assertTrue(all(1.8 <= x <= 2.2 for x in amps), amps)
        self.assertLess(min(amps), 1.9)
        self.assertGreater(max(amps), 2.1)

    def test_grid_with_vary_gives_every_grid_point_the_same_cloud(self):
        spec = {"base": BASE, "samples": 4, "seed": 9, "grid": {"controller.type": ["pid_dob", "asmc"]},
                "vary": {"backend.plant.k": {"relative": 0.2}}}
        out = self.study(spec)
        self.assertEqual(out["kind"], "grid_monte_carlo")
        self.assertEqual(len(out["runs"]), 8)
        ks = [r["point"]["backend.plant.k"] for r in out["runs"]]
        self.assertEqual(ks[:4], ks[4:])  # the same perturbed stages for both controllers
        self.assertEqual([r["point"]["controller.type"] for r in out["runs"]], ["pid_dob"] * 4 + ["asmc"] * 4)  # list order

    def test_bad_specs_name_the_axis_and_path(self):
        cases = [
            ({"base": BASE, "grid": {"reference.frequency": [1, 20000]}},
             ["reference.frequency", "point 1", "out of range"]),
            ({"base": BASE, "grid": {"reference.freq": [1]}}, ["reference.freq", "unknown field"]),
            ({"base": BASE, "grid": {"reference.frequency": {"linspace": [1, 2]}}},
             ['grid["reference.frequency"].linspace', "[a, b, n]"]),
            ({"base": BASE, "grid": {"controller.type": ["pid_dob", "nope"]}}, ["controller.type", "unknown controller"]),
            ({"base": BASE, "samples": 3, "vary": {"backend.plant.k": {"gauss": [1, 2]}}},
             ['vary["backend.plant.k"].gauss', "unknown distribution"]),
            ({"base": BASE, "samples": 3, "vary": {"controller.type": {"relative": 0.1}}},
             ['vary["controller.type"]', "not a numeric field"]),
            ({"base": BASE, "grid": {"seed": [1]}, "samples": 3, "vary": {}}, ["vary", "at least one"]),
            ({"base": BASE}, ["grid", "vary"]),
            ({"base": {"duration": -1}, "grid": {"seed": [1]}}, ["base.duration"]),
            ({"base": BASE, "grid": {"reference.frequency": {"linspace": [1, 2, 1000]},
                                     "seed": {"linspace": [0, 1, 1000]}}}, ["grid", "100000"]),
        ]
        for spec, words in cases:
            r = run("study", "-", "--json", stdin=json.dumps(spec))
            self.assertEqual(r.returncode, 2, (spec, r.stdout))
            for w in words:
                self.assertIn(w, r.stderr, spec)
            self.assertNotIn("Traceback", r.stderr)

    def test_slurm_script_runs_as_written_without_pealab_on_path(self):
        # The script's default is the absolute path of the pealab that planned it, so a node
        # without pealab on PATH runs it; $PEALAB still overrides.
        out = os.path.join(self.dir.name, "plan")
        r = run("study", "plan", self.write("grid.json", GRID), "--shards", "2", "--out", out)
        self.assertEqual(r.returncode, 0, r.stderr)
        with open(os.path.join(out, "study.slurm")) as f:
            slurm = f.read()
        self.assertIn(f'PEALAB="${{PEALAB:-{os.path.realpath(PEALAB)}}}"', slurm)
        env = {"PATH": "/usr/bin:/bin", "SLURM_ARRAY_TASK_ID": "1", "SLURM_CPUS_PER_TASK": "1"}
        self.assertIsNone(shutil.which("pealab", path=env["PATH"]))
        p = subprocess.run(["bash", os.path.join(out, "study.slurm")], env=env, capture_output=True, text=True, timeout=300)
        self.assertEqual(p.returncode, 0, p.stderr)
        with open(os.path.join(out, "result-1.json")) as f:
            self.assertEqual(json.load(f)["shard"], 1)
        p = subprocess.run(["bash", os.path.join(out, "study.slurm")], env=dict(env, PEALAB="/nonexistent/pealab"),
                           capture_output=True, text=True, timeout=60)
        self.assertNotEqual(p.returncode, 0)
        self.assertIn("/nonexistent/pealab", p.stderr)

    def test_shards_merge_bit_for_bit_and_missing_or_repeated_shards_are_reported(self):
        whole = self.study(MC)
        spec = self.write("mc.json", MC)
        out = os.path.join(self.dir.name, "shards")
        r = run("study", "plan", spec, "--shards", "3", "--out", out)
        self.assertEqual(r.returncode, 0, r.stderr)
        for name in ("shard-0.json", "shard-1.json", "shard-2.json", "study.slurm", "study-job.yaml"):
            self.assertTrue(os.path.exists(os.path.join(out, name)), name)
        with open(os.path.join(out, "study.slurm")) as f:
            slurm = f.read()
        self.assertIn("#SBATCH --array=0-2", slurm)
        self.assertIn("shard-${SLURM_ARRAY_TASK_ID}.json", slurm)
        with open(os.path.join(out, "study-job.yaml")) as f:
            job = f.read()
        for w in ("kind: Job", "completionMode: Indexed", "completions: 3", "image: pealab:", "JOB_COMPLETION_INDEX"):
            self.assertIn(w, job)
        # Each shard as its own process, all at once (as a job array would).
        procs = [subprocess.Popen([PEALAB, "study", "run-shard", os.path.join(out, f"shard-{k}.json"), "--threads", "1"],
                                  stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True) for k in range(3)]
        for p in procs:
            _, err = p.communicate(timeout=300)
            self.assertEqual(p.returncode, 0, err)
        db = os.path.join(self.dir.name, "runs.db")

        # A missing shard is reported and nothing is imported.
        hidden = os.path.join(self.dir.name, "result-1.json")
        shutil.move(os.path.join(out, "result-1.json"), hidden)
        r = run("study", "merge", out, "--db", db)
        self.assertNotEqual(r.returncode, 0)
        self.assertIn("missing shard 1 of 3", r.stderr)
        shutil.move(hidden, os.path.join(out, "result-1.json"))
        # A repeated shard too.
        shutil.copy(os.path.join(out, "result-0.json"), os.path.join(out, "result-0-again.json"))
        r = run("study", "merge", out, "--db", db)
        self.assertNotEqual(r.returncode, 0)
        self.assertIn("shard 0 appears 2 times", r.stderr)
        os.remove(os.path.join(out, "result-0-again.json"))
        if os.path.exists(db):
            with sqlite3.connect(db) as c:
                self.assertEqual(c.execute("SELECT count(*) FROM studies").fetchone()[0], 0)

        r = run("study", "merge", out, "--db", db, "--json")
        self.assertEqual(r.returncode, 0, r.stderr)
        merged = json.loads(r.stdout)
        self.assertEqual(merged["status"], "completed")
        self.assertEqual(merged["points"], 7)
        strip = lambda runs: [{k: e[k] for k in ("index", "point", "status", "metrics")} for e in runs]
        # Bit for bit: the text of every number, as stored and read back, equals the one-machine run.
        self.assertEqual(json.dumps(strip(merged["runs"])), json.dumps(strip(whole["runs"])))
        with sqlite3.connect(db) as c:
            rows = c.execute("SELECT study_id, study_index, metrics FROM runs ORDER BY study_index").fetchall()
            self.assertEqual([r[1] for r in rows], list(range(7)))
            self.assertEqual({r[0] for r in rows}, {merged["id"]})
            self.assertEqual(c.execute("SELECT count(*) FROM traces").fetchone()[0], 0)  # metrics only

    def test_plan_rejects_more_shards_than_points(self):
        r = run("study", "plan", self.write("mc.json", MC), "--shards", "8", "--out", os.path.join(self.dir.name, "s"))
        self.assertEqual(r.returncode, 2)
        self.assertIn("--shards", r.stderr)


if __name__ == "__main__":
    unittest.main(verbosity=2)
