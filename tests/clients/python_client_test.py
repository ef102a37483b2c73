"""The Python client (server/clients/python) as a user gets it: installed offline with pip into a
fresh venv that sees Debian's numpy, then driving a live `pealab serve` (real binary, temporary
database, free port). Run by ctest with Debian's python3; the test re-runs itself in the venv."""
import io
import json
import math
import os
import shutil
import subprocess
import sys
import tempfile
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
SOURCE = os.environ.get("PEALAB_CLIENT_SRC", os.path.join(HERE, "..", "..", "server", "clients", "python"))
sys.path.insert(0, os.path.join(HERE, "..", "server", "integration"))


def install_and_rerun():
    """Make the venv, pip install the client from a copy of its source, offline, and rerun this
    file inside it. Exit with the inner run's code."""
    work = tempfile.mkdtemp(prefix="pealab-pyclient-")
    try:
        venv = os.path.join(work, "venv")
        subprocess.run([sys.executable, "-m", "venv", "--system-site-packages", venv], check=True)
        src = os.path.join(work, "src")
        shutil.copytree(SOURCE, src, ignore=shutil.ignore_patterns("build", "*.egg-info", "__pycache__"))
        py = os.path.join(venv, "bin", "python")
        pip = subprocess.run([py, "-m", "pip", "install", "--no-build-isolation", "--no-index", "--disable-pip-version-check", src],
                             capture_output=True, text=True, env=dict(os.environ, PIP_NO_INPUT="1"))
        print(pip.stdout[-2000:], pip.stderr[-2000:], sep="\n")
        if pip.returncode != 0:
            print("pip install --no-index failed", file=sys.stderr)
            return 1
        shutil.rmtree(src)  # the tests must use the installed package, not the source tree
        env = dict(os.environ, PEALAB_CLIENT_IN_VENV="1")
        return subprocess.run([py, "-B", os.path.abspath(__file__), "-v"] + sys.argv[1:], env=env, cwd=work).returncode
    finally:
        shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__" and not os.environ.get("PEALAB_CLIENT_IN_VENV"):
    sys.exit(install_and_rerun())

import numpy as np  # noqa: E402  (inside the venv from here on)

import harness  # noqa: E402
import pealab  # noqa: E402

SMALL = {"name": "client sine", "duration": 0.5, "settle": 0.1, "dt": 0.0002,
         "reference": {"type": "sine", "amplitude": 2.0, "frequency": 2.0, "offset": 5.0},
         "controller": {"type": "pid_dob"}}


class Updates(list):
    def __call__(self, info):
        self.append(info)


class ClientTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.server = harness.Server(workers=2).start()
        cls.lab = pealab.Lab(f"http://127.0.0.1:{cls.server.port}")

    @classmethod
    def tearDownClass(cls):
        cls.server.cleanup()

    def test_installed_from_the_venv_not_the_tree(self):
        self.assertIn(os.path.join("venv", "lib"), pealab.__file__)

    def test_run_waits_and_returns_the_stored_run(self):
        updates = Updates()
        run = self.lab.run(SMALL, progress=updates)
        self.assertEqual(run.status, "completed")
        self.assertEqual(run, {**self.lab.get(run.id), "warnings": run.warnings})
        self.assertGreater(run.metrics["e_rms"], 0)
        self.assertEqual(run.config["controller"]["type"], "pid_dob")
        self.assertTrue(updates and updates[-1].get("done"), updates)
        self.assertTrue(all(0 <= u["fraction"] <= 1 for u in updates))

    def test_run_from_a_preset_id_and_a_file(self):
        run = self.lab.run("sine_2hz", progress=False)
        self.assertEqual(run.scenario, "sine_2hz")
        path = os.path.join(tempfile.mkdtemp(), "e.json")
        with open(path, "w") as f:
            json.dump(SMALL, f)
        self.assertEqual(self.lab.run(path, progress=False).name, "client sine")
        with self.assertRaises(pealab.PealabError) as cm:
            self.lab.run("no_such_preset", progress=False)
        self.assertIn("sine_1hz", cm.exception.message)

    def test_errors_carry_the_servers_field_and_message(self):
        with self.assertRaises(pealab.PealabError) as cm:
            self.lab.run(dict(SMALL, controller={"type": "pid_dob", "params": {"kp": -1}}), progress=False)
        e = cm.exception
        self.assertEqual(e.status, 400)
        self.assertEqual(e.field, "controller.params.kp")
        self.assertIn("out of range", e.message)
        self.assertIn("controller.params.kp", str(e))
        with self.assertRaises(pealab.PealabError) as cm:
            self.lab.get(987654)
        self.assertEqual(cm.exception.status, 404)
        self.assertIn("987654", cm.exception.message)
        done = self.lab.run(SMALL, progress=False)
        with self.assertRaises(pealab.PealabError) as cm:  # a 409 keeps its message
            self.lab.stop(done.id)
        self.assertEqual(cm.exception.status, 409)
        self.assertIn("completed", cm.exception.message)
        with self.assertRaises(pealab.PealabError) as cm:
            self.lab.trace(self.lab.run(SMALL, progress=False).id, channels=["nope"])
        self.assertEqual((cm.exception.status, cm.exception.field), (400, "channels"))

    def test_unreachable_server_is_a_pealab_error(self):
        with self.assertRaises(pealab.PealabError) as cm:
            pealab.Lab("http://127.0.0.1:9", timeout=2).health()
        self.assertIsNone(cm.exception.status)
        self.assertIn("cannot reach", cm.exception.message)
        with self.assertRaises(ValueError):
            pealab.Lab("127.0.0.1:8080")

    def test_trace_is_numpy_arrays(self):
        run = self.lab.run(SMALL, progress=False)
        tr = self.lab.trace(run.id)
        self.assertEqual(tr.channels[0], "t")
        self.assertEqual(set(tr.channels), set(run.channels))
        for c in tr.channels:
            self.assertIsInstance(tr[c], np.ndarray)
            self.assertEqual(tr[c].dtype, np.float64)
            self.assertEqual(len(tr[c]), run.samples)
        self.assertEqual(tr.units["x"], "um")
        np.testing.assert_allclose(tr["e"], tr["x"] - tr["xd"], atol=1e-12)
        part = self.lab.trace(run.id, channels=["x"], window=(0.2, 0.3))
        self.assertEqual(part.channels, ["t", "x"])
        self.assertTrue(0.2 - 1e-9 <= part["t"].min() and part["t"].max() <= 0.3 + 1e-9)
        self.assertEqual(len(part["t"]), 501)
        dec = self.lab.trace(run.id, channels="x", max_points=100)
        self.assertTrue(dec.decimated)
        self.assertLessEqual(len(dec["t"]), 100)
        self.assertEqual(dec["x"].max(), tr["x"].max())  # min/max decimation keeps the peaks

    def test_pandas_is_optional(self):
        run = self.lab.run(SMALL, progress=False)
        try:
            import pandas  # noqa: F401
        except ImportError:
            with self.assertRaises(ImportError) as cm:
                self.lab.trace(run.id, frame=True)
            self.assertIn("pandas", str(cm.exception))
        else:
            df = self.lab.trace(run.id, frame=True)
            self.assertEqual(list(df.columns), run.channels)
            self.assertEqual(len(df), run.samples)

    def test_runs_filters_and_pages(self):
        ids = [self.lab.run(dict(SMALL, name=f"page {i}"), progress=False).id for i in range(3)]
        got = self.lab.runs(q="page ")
        self.assertEqual(sorted(r.id for r in got), sorted(ids))
        self.assertEqual(len(self.lab.runs(q="page ", limit=2)), 2)
        self.assertTrue(all(r.controller == "pid_dob" for r in self.lab.runs(controller="pid_dob")))
        with self.assertRaises(pealab.PealabError) as cm:
            self.lab.runs(status="nonsense")
        self.assertEqual((cm.exception.status, cm.exception.field), (400, "status"))

    def test_tags_note_and_filters_by_tag_metric_and_param(self):
        a = self.lab.run(dict(SMALL, name="tagged a"), progress=False)
        b = self.lab.run(dict(SMALL, name="tagged b", controller={"type": "pid_dob", "params": {"kp": 0.9}}), progress=False)
        u = self.lab.update(a.id, tags=["py-client", "baseline", "py-client"], note="first")
        self.assertEqual((u.tags, u.note), (["baseline", "py-client"], "first"))
        self.lab.update(b.id, tags=["py-client"])
        self.assertEqual(self.lab.get(b.id).note, "")
        self.assertEqual(sorted(r.id for r in self.lab.runs(tag="py-client")), sorted([a.id, b.id]))
        self.assertEqual([r.id for r in self.lab.runs(tag=["py-client", "baseline"])], [a.id])
        lo = min(a.metrics["e_rms"], b.metrics["e_rms"])
        got = self.lab.runs(tag="py-client", where=f"metrics.e_rms<={lo!r}")
        self.assertEqual([r.id for r in got], [a.id if a.metrics["e_rms"] == lo else b.id])
        kp = self.lab.runs(tag="py-client", where=["params.kp=0.9", "metrics.e_rms>0"])
        self.assertEqual([r.id for r in kp], [b.id])
        for bad, field in ((dict(where="metrics.e_rms~1"), "where"), (dict(where="bogus.x<1"), "where"),
                           (dict(where="metrics.e_rms<abc"), "where"), (dict(tag="a,b,c,d,e"), "tag")):
            with self.assertRaises(pealab.PealabError) as cm:
                self.lab.runs(**bad)
            self.assertEqual((cm.exception.status, cm.exception.field), (400, field), bad)
        with self.assertRaises(pealab.PealabError) as cm:
            self.lab.update(a.id, tags=["x" * 65])
        self.assertEqual((cm.exception.status, cm.exception.field), (400, "tags[0]"))
        with self.assertRaises(pealab.PealabError) as cm:
            self.lab.update(10 ** 9, note="nobody")
        self.assertEqual(cm.exception.status, 404)

    def test_provenance_of_a_preset_run(self):
        self.lab.save_gain_preset("py lab 1", "pid_dob", {"kp": 0.8})
        run = self.lab.run(dict(SMALL, controller={"type": "pid_dob", "preset": "py lab 1"}), progress=False)
        self.assertEqual(run.preset, "py lab 1")
        self.assertEqual(run.config["controller"]["params"]["kp"], 0.8)
        self.assertIsNone(run.tune_job)
        listed = self.lab.runs(q=run.name, limit=1)
        self.assertEqual(listed[0].preset, "py lab 1")

    def test_compare_metrics_of_more_runs_than_traces_allow(self):
        limits = self.lab.http.json("GET", "/api/limits")
        n = int(limits["max_compare"]["value"]) + 2
        self.assertGreaterEqual(limits["max_compare_metrics"]["value"], n)
        ids = [self.lab.run(dict(SMALL, name=f"many {i}", duration=0.1, settle=0.02), wait=False).id for i in range(n)]
        for i in ids:
            self.lab.wait(i, progress=False)
        c = self.lab.compare(ids, traces=False)
        self.assertEqual([r.id for r in c.runs], ids)
        self.assertEqual(sorted(c.table["e_rms"]), sorted(ids))
        self.assertFalse(c.traces)
        with self.assertRaises(pealab.PealabError) as cm:
            self.lab.compare(ids)  # with traces: at most max_compare
        self.assertEqual((cm.exception.status, cm.exception.field), (400, "ids"))

    def test_compare_aligns_metrics_and_traces(self):
        a = self.lab.run(SMALL, progress=False)
        b = self.lab.run(dict(SMALL, controller={"type": "open_loop"}), progress=False)
        c = self.lab.compare([a.id, b.id], max_points=400)
        self.assertEqual([r.id for r in c.runs], [a.id, b.id])
        self.assertAlmostEqual(c.table["e_rms"][a.id], a.metrics["e_rms"])
        self.assertAlmostEqual(c.table["e_rms"][b.id], b.metrics["e_rms"])
        self.assertEqual(c.units["e_rms"], "um")
        self.assertIsInstance(c.traces[a.id]["x"], np.ndarray)
        self.assertLessEqual(len(c.traces[a.id]["t"]), 400)

    def test_frf_of_a_chirp(self):
        chirp = dict(SMALL, duration=4, reference={"type": "chirp", "amplitude": 1.0, "offset": 5.0, "f0": 1, "f1": 50})
        run = self.lab.run(chirp, progress=False)
        frf = self.lab.frf(run.id)
        for k in ("f", "mag_db", "phase_deg", "coherence"):
            self.assertIsInstance(frf[k], np.ndarray)
            self.assertEqual(len(frf[k]), len(frf["f"]))
        band = (frf["f"] > 2) & (frf["f"] < 20)
        self.assertGreater(band.sum(), 3)
        self.assertGreater(np.median(frf["coherence"][band]), 0.9)
        self.assertLess(np.max(np.abs(frf["mag_db"][band])), 6)  # xd -> x tracks in the band
        self.assertEqual(frf["valid"].dtype, np.bool_)
        self.assertEqual(len(frf["valid"]), len(frf["f"]))
        with self.assertRaises(pealab.PealabError) as cm:
            self.lab.frf(run.id, input="nope")
        self.assertEqual(cm.exception.field, "input")

    def test_loop_of_a_probed_run(self):
        # The stage held at 5 um, a bin-synchronous multisine at u (0.2 s period, 5 Hz..1 kHz,
        # Schroeder phases): GET /api/runs/{id}/loop as numpy arrays, its margins as numbers.
        n = 200
        tones = [{"amplitude": 0.02 * math.sqrt(2 / n), "frequency": 5.0 * k,
                  "phase": math.fmod(-math.pi * k * (k - 1) / n, 2 * math.pi)} for k in range(1, n + 1)]
        held = dict(SMALL, duration=1.4, settle=0.3, reference={"type": "step", "initial": 5, "final": 5, "time": 0},
                    metrics={"from": 0.2, "to": 1.4},
                    excitation={"at": "u", "signal": {"type": "multisine", "period": 0.2, "tones": tones}})
        run = self.lab.run(held, progress=False)
        loop = self.lab.loop(run.id)
        self.assertEqual(loop["at"], "u")
        for name in ("S", "T"):
            f = loop[name]["f"]
            self.assertIsInstance(f, np.ndarray)
            for k in ("mag_db", "phase_deg", "coherence", "valid"):
                self.assertEqual(len(loop[name][k]), len(f), f"{name}.{k}")
            self.assertGreater(int(np.sum(loop[name]["valid"])), 50, f"{name}: the tones' bins are valid")
        ms = loop["margins"]["ms_db"]
        self.assertTrue(math.isfinite(ms) and ms > 0, ms)
        # Ms is the peak of |S| over the valid bins, as the answer reports it.
        valid = loop["S"]["valid"]
        self.assertEqual(valid.dtype, np.bool_)
        self.assertAlmostEqual(float(np.max(loop["S"]["mag_db"][valid])), ms, delta=0.05)
        plain = self.lab.run(SMALL, progress=False)
        with self.assertRaises(pealab.PealabError) as cm:
            self.lab.loop(plain.id)
        self.assertIn("no probe", cm.exception.message)

    def test_study_with_progress(self):
        spec = {"name": "client study", "base": SMALL, "grid": {"reference.frequency": [1, 2, 5]}, "keep_traces": 0}
        updates = Updates()
        st = self.lab.study(spec, progress=updates)
        self.assertEqual(st.status, "completed")
        self.assertEqual(st.points, 3)
        rows = st.rows()
        self.assertEqual([r["reference.frequency"] for r in rows], [1, 2, 5])
        self.assertTrue(all(r["e_rms"] > 0 and r["status"] == "completed" for r in rows))
        self.assertTrue(updates[-1]["done"])
        with self.assertRaises(pealab.PealabError) as cm:
            self.lab.study({"name": "bad", "base": SMALL, "grid": {"reference.frequency": {"linspace": [1, 2]}}})
        self.assertEqual(cm.exception.status, 400)
        self.assertIn("reference.frequency", cm.exception.field)

    def test_tune_with_progress(self):
        updates = Updates()
        job = self.lab.tune("pid_dob", budget=3, seed=1, scenarios=["sine_10hz"], name="client tuned", progress=updates)
        self.assertEqual(job.status, "completed")
        self.assertTrue(job.preset_saved)
        self.assertEqual(job.progress["evaluations"], 3)
        self.assertIn("client tuned", [p.name for p in self.lab.gain_presets()])
        with self.assertRaises(pealab.PealabError) as cm:
            self.lab.tune("pid_dob", budget=100000)
        self.assertEqual(cm.exception.field, "budget")

    def test_set_params_and_stop_a_realtime_run(self):
        run = self.lab.run(dict(SMALL, duration=30), pace="realtime", wait=False)
        self.server.wait_status(run.id, ("running",))
        applied = self.lab.set_params(run.id, kp=1.0)
        self.assertEqual(applied.applied, {"kp": 1.0})
        with self.assertRaises(pealab.PealabError) as cm:
            self.lab.set_params(run.id, kp=-1)
        self.assertEqual(cm.exception.field, "kp")
        self.lab.stop(run.id)
        ended = self.lab.wait(run.id, progress=False)
        self.assertEqual(ended.status, "stopped")
        self.assertIn("param", [e.kind for e in self.lab.events(run.id)])

    def test_download_mat_and_csv(self):
        run = self.lab.run(SMALL, progress=False)
        d = tempfile.mkdtemp()
        mat = self.lab.download(run.id, os.path.join(d, "r.mat"))
        with open(mat, "rb") as f:
            self.assertTrue(f.read(116).startswith(b"MATLAB 5.0 MAT-file"))
        csv = self.lab.download(run.id, os.path.join(d, "r.csv"), format="csv", channels=["x"])
        with open(csv) as f:
            self.assertTrue(f.readline().startswith(f"# pealab run {run.id}"))

    def test_progress_on_stderr_by_default(self):
        err = io.StringIO()
        old, sys.stderr = sys.stderr, err
        try:
            self.lab.run(SMALL)
        finally:
            sys.stderr = old
        self.assertRegex(err.getvalue(), r"run \d+: completed")


class TokenTest(unittest.TestCase):
    def test_token_is_sent_and_a_missing_one_refused(self):
        with harness.Server(token="s3cret-client-token-0123") as s:
            url = f"http://127.0.0.1:{s.port}"
            with self.assertRaises(pealab.PealabError) as cm:
                pealab.Lab(url).run(SMALL, progress=False)
            self.assertEqual(cm.exception.status, 401)
            self.assertEqual(pealab.Lab(url, token="s3cret-client-token-0123").run(SMALL, progress=False).status, "completed")
            os.environ["PEALAB_TOKEN"] = "s3cret-client-token-0123"
            try:
                self.assertEqual(pealab.Lab(url).run(SMALL, progress=False).status, "completed")
            finally:
                del os.environ["PEALAB_TOKEN"]


if __name__ == "__main__":
    unittest.main()
