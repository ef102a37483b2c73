#!/usr/bin/env python3
"""`pealab study`: grid and Monte-Carlo points, metrics equal to `pealab run`, clear errors, and the
sharded path (plan -> run-shard as separate processes -> merge into the run store) equal to the
one-machine run bit for bit, with missing or repeated shards reported. Merge trusts nothing it
reads: an edited, forged, foreign, malformed or incomplete result is refused naming its file and
nothing is stored; merging the same results twice stores one study."""
import copy
import hashlib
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

    def test_a_tuned_preset_in_the_base_with_the_controller_type_as_an_axis(self):
        # One study compares the tuned sets of two types over frequency, each point's window its
        # last period; every point equals `pealab run` with the committed tuned params spelled out.
        here = os.path.dirname(os.path.abspath(__file__))
        tuned = {t: json.load(open(os.path.join(here, "..", "..", "..", "server", "presets", "tuned", f"{t}.json")))["params"]
                 for t in ("pid_dob", "olnn_smc")}
        base = dict(copy.deepcopy(BASE), duration=1.0, metrics={"periods": 1},
                    controller={"type": "pid_dob", "preset": "tuned"})
        spec = {"name": "tuned vs tuned", "base": base,
                "grid": {"controller.type": ["pid_dob", "olnn_smc"], "reference.frequency": [1.0, 5.0]}}
        out = self.study(spec)
        self.assertEqual(out["points"], 4)
        for r in out["runs"]:
            self.assertEqual(r["status"], "completed", r)
            cfg = copy.deepcopy(BASE)
            cfg.update(duration=1.0, controller={"type": r["point"]["controller.type"],
                                                 "params": tuned[r["point"]["controller.type"]]})
            f = r["point"]["reference.frequency"]
            cfg["reference"]["frequency"] = f
            cfg["metrics"] = {"from": 1.0 - 1.0 / f, "to": 1.0}  # what "periods": 1 makes
            single = run("run", self.write("point.json", cfg))
            self.assertEqual(single.returncode, 0, single.stderr)
            self.assertEqual(json.loads(single.stdout)["metrics"], r["metrics"], r["point"])
        # The same preset named in `pealab run` is the same run.
        one = dict(copy.deepcopy(base), reference=dict(BASE["reference"], frequency=5.0))
        named = run("run", self.write("named.json", one))
        self.assertEqual(named.returncode, 0, named.stderr)
        self.assertEqual(json.loads(named.stdout)["metrics"], out["runs"][1]["metrics"])
        # A type without that preset is refused, naming the point and the field.
        bad = copy.deepcopy(spec)
        bad["grid"]["controller.type"] = ["pid_dob", "open_loop"]
        r = run("study", self.write("bad.json", bad), "--json")
        self.assertEqual(r.returncode, 2, r.stderr)
        self.assertIn("controller.preset", r.stderr)
        self.assertIn("open_loop", r.stderr)
        # Two periods of 1 Hz do not fit a 1 s run: refused with the allowed range.
        base2 = dict(base, metrics={"periods": 2})
        r = run("study", self.write("long.json", dict(spec, base=base2)), "--json")
        self.assertEqual(r.returncode, 2, r.stderr)
        self.assertIn("metrics.periods", r.stderr)
        self.assertIn("allowed [0.5, 1]", r.stderr)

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

    def test_axes_run_in_the_order_written(self):
        spec = {"base": BASE, "grid": {"seed": [1, 2], "controller.type": ["pid_dob", "asmc"]}}
        out = self.study(spec)
        self.assertEqual(out["axes"], ["seed", "controller.type"])
        self.assertEqual([(r["point"]["seed"], r["point"]["controller.type"]) for r in out["runs"]],
                         [(1, "pid_dob"), (1, "asmc"), (2, "pid_dob"), (2, "asmc")])  # the last axis fastest
        spec["grid"] = {"controller.type": ["pid_dob", "asmc"], "seed": [1, 2]}
        self.assertEqual([(r["point"]["controller.type"], r["point"]["seed"]) for r in self.study(spec)["runs"]],
                         [("pid_dob", 1), ("pid_dob", 2), ("asmc", 1), ("asmc", 2)])

    def test_a_stage_is_never_a_study_backend(self):
        for spec, field in (({"base": dict(BASE, backend={"type": "stage", "name": "bench"}), "grid": {"seed": [1, 2]}},
                             "base.backend.type"),
                            ({"base": BASE, "grid": {"backend.type": ["sim", "stage"]}}, "backend.type")):
            r = run("study", "-", "--json", stdin=json.dumps(spec))
            self.assertEqual(r.returncode, 2, r.stdout)
            self.assertIn(field, r.stderr)
            self.assertIn("simulated stage", r.stderr)

    def test_metrics_only_points_are_not_held_to_the_trace_size_limit(self):
        # 400 s of olnn_smc at 5 kHz: 2.0 M samples x 22 channels, beyond the 4e7-value trace limit
        # for `pealab run`; a study point keeps no trace, so it runs (the CPU bound still holds).
        long = dict(BASE, duration=400.0, metrics={"from": 399.0, "to": 400.0},
                    controller={"type": "olnn_smc", "params": {}})
        r = run("run", "-", stdin=json.dumps(long))
        self.assertEqual(r.returncode, 2, r.stderr)
        self.assertIn("exceeds the limit of 40000000 values", r.stderr)
        out = self.study({"base": long, "grid": {"seed": [1]}})
        self.assertEqual(out["runs"][0]["status"], "completed", out)
        self.assertGreater(out["runs"][0]["metrics"]["samples"], 4000)

    def test_plan_rejects_more_shards_than_points(self):
        r = run("study", "plan", self.write("mc.json", MC), "--shards", "8", "--out", os.path.join(self.dir.name, "s"))
        self.assertEqual(r.returncode, 2)
        self.assertIn("--shards", r.stderr)


SMALL = {"name": "small", "base": dict(BASE, duration=0.2, metrics={"from": 0.1, "to": 0.2}),
         "grid": {"reference.frequency": [1.0, 2.0, 3.0], "controller.type": ["pid_dob", "asmc"]}}
OTHER = {"name": "other", "base": dict(BASE, duration=0.2, metrics={"from": 0.1, "to": 0.2}),
         "grid": {"seed": [1, 2, 3, 4, 5, 6]}}


def dump(doc):
    """The bytes pealab writes for a document (nlohmann's compact dump): what its digest covers."""
    return json.dumps(doc, separators=(",", ":"), ensure_ascii=False)


def forge(doc):
    """Recomputes a result's digest the way pealab does: an attacker who knows the scheme."""
    body = {k: v for k, v in doc.items() if k != "result_digest"}
    doc["result_digest"] = hashlib.sha256(dump(body).encode()).hexdigest()
    return doc


class MergeTrustsNothing(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory()
        cls.good = cls.shards(SMALL, "good", 3)
        cls.other = cls.shards(OTHER, "other", 3)

    @classmethod
    def tearDownClass(cls):
        cls.tmp.cleanup()

    @classmethod
    def shards(cls, spec, name, n):
        p = os.path.join(cls.tmp.name, name + ".json")
        with open(p, "w") as f:
            json.dump(spec, f)
        out = os.path.join(cls.tmp.name, name)
        r = run("study", "plan", p, "--shards", str(n), "--out", out)
        assert r.returncode == 0, r.stderr
        for k in range(n):
            r = run("study", "run-shard", os.path.join(out, f"shard-{k}.json"), "--threads", "1")
            assert r.returncode == 0, r.stderr
        return out

    def copy(self, src=None):
        d = tempfile.mkdtemp(dir=self.tmp.name)
        shutil.rmtree(d)
        shutil.copytree(src or self.good, d)
        return d

    def load(self, d, k):
        with open(os.path.join(d, f"result-{k}.json")) as f:
            return json.load(f)

    def save(self, d, k, doc, text=None):
        with open(os.path.join(d, f"result-{k}.json"), "w") as f:
            f.write(text if text is not None else dump(doc) + "\n")

    def refused(self, d, *words):
        db = os.path.join(d, "runs.db")
        r = run("study", "merge", d, "--db", db)
        self.assertEqual(r.returncode, 1, r.stdout + r.stderr)
        for w in words:
            self.assertIn(w, r.stderr)
        for bad in ("Traceback", "terminate called", "Segmentation", "Aborted"):
            self.assertNotIn(bad, r.stderr)
        if os.path.exists(db):  # a failed merge leaves nothing behind
            with sqlite3.connect(db) as c:
                self.assertEqual(c.execute("SELECT count(*) FROM studies").fetchone()[0], 0)
                self.assertEqual(c.execute("SELECT count(*) FROM runs").fetchone()[0], 0)
        return r.stderr

    def test_the_digest_scheme_is_what_this_test_forges(self):
        for k in range(3):
            doc = self.load(self.good, k)
            self.assertEqual(forge(copy.deepcopy(doc))["result_digest"], doc["result_digest"])

    def test_edited_content_does_not_match_its_digest(self):
        d = self.copy()
        doc = self.load(d, 1)
        doc["runs"][0]["metrics"]["e_rms"] *= 0.5
        self.save(d, 1, doc)
        self.refused(d, "result-1.json", "does not match its digest")

    def test_an_edited_spec_does_not_match_its_spec_digest(self):
        d = self.copy()
        doc = self.load(d, 0)
        doc["spec"]["base"]["duration"] = 0.3
        self.save(d, 0, forge(doc))
        self.refused(d, "result-0.json", "spec does not match its spec digest")

    def test_a_moved_point_is_not_the_specs(self):
        d = self.copy()
        doc = self.load(d, 0)
        doc["runs"][1]["point"] = {"reference.frequency": 999999, "seed": -5}
        self.save(d, 0, forge(doc))
        self.refused(d, "result-0.json", "point 1 is", "the spec's point 1 is")

    def test_fewer_points_or_shards_than_the_spec_has(self):
        d = self.copy()
        doc = self.load(d, 0)
        for k in (1, 2):
            os.remove(os.path.join(d, f"result-{k}.json"))
        doc.update(points=2, shards=1, begin=0, end=2)
        self.save(d, 0, forge(doc))
        self.refused(d, "result-0.json", "says 2 points; its spec has 6")
        doc.update(points=6)
        self.save(d, 0, forge(doc))
        self.refused(d, "result-0.json", "shard 0 of 1 is [0, 6)")

    def test_a_shard_count_that_differs(self):
        d = self.copy()
        doc = self.load(d, 2)
        doc["shards"] = 4
        self.save(d, 2, forge(doc))
        self.refused(d, "result-2.json", "shard")

    def test_metrics_that_cannot_be_a_points(self):
        cases = [("completed without metrics", lambda r: r.update(metrics=None)),
                 ("is not a number", lambda r: r["metrics"].update(e_rms="x" * (5 << 20))),
                 ("unknown status", lambda r: r.update(status="great")),
                 ("failed without a reason", lambda r: r.update(status="failed", metrics=None)),
                 ('metrics has no "e_rms"', lambda r: r["metrics"].pop("e_rms")),
                 ('metrics has an unknown "e_best"', lambda r: r["metrics"].update(e_best=0.0)),
                 ('metric "e_rms" is -1', lambda r: r["metrics"].update(e_rms=-1)),
                 ('metric "samples" is 1.5; expected a count', lambda r: r["metrics"].update(samples=1.5)),
                 ('metric "diagnostics.chatter_fraction" is 2', lambda r: r["metrics"]["diagnostics"].update(chatter_fraction=2)),
                 ('diagnostics has no "warnings"', lambda r: r["metrics"]["diagnostics"].pop("warnings"))]
        for words, edit in cases:
            d = self.copy()
            doc = self.load(d, 1)
            edit(doc["runs"][0])
            self.save(d, 1, forge(doc))
            self.refused(d, "result-1.json", words)

    def test_a_foreign_result_is_named_by_file(self):
        d = self.copy()
        shutil.copy(os.path.join(self.other, "result-1.json"), os.path.join(d, "result-9.json"))
        self.refused(d, "result-9.json: a result of another study", '"other"', '"small"')

    def test_malformed_files_are_errors_naming_the_file(self):
        d = self.copy()
        doc = self.load(d, 1)
        doc["shard"] = "0"
        self.save(d, 1, forge(doc))
        self.refused(d, "result-1.json", '"shard" is "0"')
        d = self.copy()
        self.save(d, 2, None, text='{"pealab_study_result": 1, "runs": ' + "[" * 100000 + "]" * 100000 + "}")
        self.refused(d, "result-2.json", "nested deeper than 64")
        d = self.copy()
        self.save(d, 0, None, text='{"pealab_study_result": 1, "runs": [')
        self.refused(d, "result-0.json", "invalid JSON")
        # Entries that are not regular files: a looping symlink, a directory, a FIFO (never read).
        d = self.copy()
        os.remove(os.path.join(d, "result-0.json"))
        os.symlink("result-0.json", os.path.join(d, "result-0.json"))
        os.remove(os.path.join(d, "result-1.json"))
        os.mkdir(os.path.join(d, "result-1.json"))
        os.remove(os.path.join(d, "result-2.json"))
        os.mkfifo(os.path.join(d, "result-2.json"))
        self.refused(d, "result-0.json: unreadable", "result-1.json: not a regular file", "result-2.json: not a regular file")
        # The same for run-shard's input.
        d = self.copy()
        with open(os.path.join(d, "shard-0.json")) as f:
            shard = json.load(f)
        shard["shard"] = "0"
        with open(os.path.join(d, "shard-0.json"), "w") as f:
            json.dump(shard, f)
        r = run("study", "run-shard", os.path.join(d, "shard-0.json"))
        self.assertEqual(r.returncode, 2, r.stderr)
        self.assertIn('"shard" is "0"', r.stderr)
        self.assertIn("shard-0.json", r.stderr)

    def test_merging_the_same_results_twice_stores_one_study(self):
        d = self.copy()
        db = os.path.join(d, "runs.db")
        first = run("study", "merge", d, "--db", db, "--json")
        self.assertEqual(first.returncode, 0, first.stderr)
        merged = json.loads(first.stdout)
        self.assertEqual((merged["status"], merged["points"], len(merged["runs"])), ("completed", 6, 6))
        self.assertEqual(merged["axes"], ["reference.frequency", "controller.type"])
        again = run("study", "merge", d, "--db", db)
        self.assertEqual(again.returncode, 0, again.stderr)
        self.assertIn("already merged", again.stdout)
        with sqlite3.connect(db) as c:
            self.assertEqual(c.execute("SELECT count(*) FROM studies").fetchone()[0], 1)
            self.assertEqual(c.execute("SELECT count(*) FROM runs").fetchone()[0], 6)
            self.assertEqual(c.execute("SELECT count(*) FROM runs WHERE status IN ('queued', 'running')").fetchone()[0], 0)


if __name__ == "__main__":
    unittest.main(verbosity=2)
