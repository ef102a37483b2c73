"""Crash safety of the real server: kill -9 mid-run (and at random moments while results are
being written), restart on the same database: it is consistent, every stored run is intact, and
runs that were queued or running are `interrupted` with a reason. SIGTERM drains: the running
run stops cleanly and is stored."""
import os
import random
import shutil
import sqlite3
import subprocess
import sys
import tempfile
import time
import unittest

import harness
from harness import experiment


def integrity(db):
    con = sqlite3.connect(db)
    try:
        return con.execute("PRAGMA integrity_check").fetchone()[0], con.execute("PRAGMA foreign_key_check").fetchall()
    finally:
        con.close()


class CrashTest(unittest.TestCase):
    def setUp(self):
        self.dir = tempfile.mkdtemp(prefix="pealab-crash-")

    def tearDown(self):
        shutil.rmtree(self.dir, ignore_errors=True)

    def test_second_server_on_the_same_db_is_refused(self):
        s = harness.Server(db_dir=self.dir, workers=1).start()
        self.addCleanup(s.stop)
        st, r = s.post("/api/runs", dict(experiment(1.0, name="running while a second server starts"), pace="realtime"))
        self.assertEqual(st, 201)
        running = r["id"]
        s.wait_status(running, ("running",))
        p = subprocess.run([harness.PEALAB, "serve", "--listen", "127.0.0.1:0", "--db", s.db],
                           capture_output=True, text=True, timeout=20)
        self.assertEqual(p.returncode, 2, p.stderr)
        self.assertIn(f"database {s.db} is in use by another pealab serve (pid {s.proc.pid}", p.stderr)
        self.assertNotIn("listening on", p.stdout)
        run = s.wait_status(running)
        self.assertEqual(run["status"], "completed", "the first server's run is not marked interrupted")
        self.assertIsNone(run["error"])
        st, t = s.get(f"/api/runs/{running}/trace?max_points=100")
        self.assertEqual(st, 200)
        # kill -9 releases the lock: the next server starts on the same database.
        s.kill9()
        s2 = harness.Server(db_dir=self.dir, workers=1).start()
        try:
            st, run = s2.get(f"/api/runs/{running}")
            self.assertEqual(run["status"], "completed")
        finally:
            s2.stop()

    def test_kill9_mid_run_then_restart(self):
        s = harness.Server(db_dir=self.dir, workers=1).start()
        self.addCleanup(s.stop)
        st, r = s.post("/api/runs", experiment(1.0, name="done before the crash"))
        done = s.wait_status(r["id"])
        st, full_before = s.get(f"/api/runs/{done['id']}/trace")
        st, r = s.post("/api/runs", dict(experiment(30.0, name="running at the crash"), pace="realtime"))
        running = r["id"]
        st, r = s.post("/api/runs", experiment(0.5, name="queued at the crash"))
        queued = r["id"]
        s.wait_status(running, ("running",))
        st, _ = s.request("PATCH", f"/api/runs/{running}/params", {"k": 30000.0})
        self.assertEqual(st, 200)
        s.kill9()

        s2 = harness.Server(db_dir=self.dir, workers=1).start()
        try:
            st, run = s2.get(f"/api/runs/{running}")
            self.assertEqual(run["status"], "interrupted")
            self.assertIn("stopped before the run finished", run["error"])
            self.assertIn("was running", run["error"])
            self.assertTrue(any(e["kind"] == "param" for e in run["events"]), "events written before the crash stay")
            st, q = s2.get(f"/api/runs/{queued}")
            self.assertEqual(q["status"], "interrupted")
            self.assertIn("was queued", q["error"])
            st, d = s2.get(f"/api/runs/{done['id']}")
            self.assertEqual(d["status"], "completed")
            self.assertEqual(d["metrics"], done["metrics"])
            st, full_after = s2.get(f"/api/runs/{done['id']}/trace")
            self.assertEqual(full_after, full_before, "a stored run is intact, bit for bit")
            st, r = s2.get(f"/api/runs/{running}/trace")
            self.assertEqual(st, 409)
            st, r = s2.post("/api/runs", experiment(0.1))
            self.assertEqual(s2.wait_status(r["id"])["status"], "completed", "the restarted server works")
        finally:
            s2.stop()
        self.assertEqual(integrity(s.db), ("ok", []))

    def test_kill9_while_results_are_written(self):
        # 12 fast runs of 10 s (50,500 samples x 7 channels, 2.8 MB of trace each, a few ms of
        # work each on 2 workers) and a SIGKILL a few ms in: some are stored, some are being
        # written, some are queued.
        rng = random.Random(4)
        total = 0
        for round_ in range(3):
            s = harness.Server(db_dir=self.dir, workers=2).start()
            self.addCleanup(s.stop)
            for i in range(12):
                s.post("/api/runs", experiment(10.0, name=f"r{round_}-{i}"))
            time.sleep(0.005 if round_ == 0 else rng.uniform(0.005, 0.08))
            s.kill9()
            total += 12
            self.assertEqual(integrity(s.db), ("ok", []))
        s = harness.Server(db_dir=self.dir, workers=2).start()
        try:
            st, page = s.get("/api/runs?limit=500")
            self.assertEqual(page["total"], total)
            statuses = {}
            for run in page["runs"]:
                statuses[run["status"]] = statuses.get(run["status"], 0) + 1
                self.assertIn(run["status"], ("completed", "interrupted"))
                st, d = s.get(f"/api/runs/{run['id']}")
                if run["status"] == "completed":
                    st, t = s.get(f"/api/runs/{run['id']}/trace?channels=x,u")
                    self.assertEqual(t["n"], d["total_steps"], "a completed run has all its samples")
                    self.assertEqual(len(t["columns"]["u"]), d["total_steps"])
                    self.assertEqual(d["samples"], d["total_steps"])
                    self.assertIsNotNone(d["metrics"])
                else:
                    self.assertTrue(d["error"])
                    self.assertIsNone(d["metrics"])
                    st, _ = s.get(f"/api/runs/{run['id']}/trace")
                    self.assertEqual(st, 409, "an interrupted run has no half trace")
            print("after 3 kills:", statuses, file=sys.stderr)
            self.assertGreater(statuses.get("interrupted", 0), 0, "the kills landed while runs were pending")
        finally:
            s.stop()

    @harness.timing  # asserts a time
    def test_sigterm_drains(self):
        s = harness.Server(db_dir=self.dir, workers=1).start()
        self.addCleanup(s.stop)
        st, r = s.post("/api/runs", dict(experiment(30.0, name="running at SIGTERM"), pace="realtime"))
        running = r["id"]
        st, r = s.post("/api/runs", experiment(0.5, name="queued at SIGTERM"))
        queued = r["id"]
        s.wait_status(running, ("running",))
        time.sleep(0.3)
        ws = s.ws(f"/api/runs/{running}/stream")
        t0 = time.time()
        rc = s.stop()
        self.assertEqual(rc, 0)
        self.assertLess(time.time() - t0, 5.0)
        msgs = ws.messages()
        self.assertEqual(msgs[-1]["type"], "final")
        self.assertEqual(msgs[-1]["status"], "stopped")
        s2 = harness.Server(db_dir=self.dir, workers=1).start()
        try:
            st, run = s2.get(f"/api/runs/{running}")
            self.assertEqual(run["status"], "stopped")
            self.assertGreater(run["samples"], 1000)
            self.assertEqual(run["events"][-2]["kind"], "stop")
            self.assertIn("SIGTERM", run["events"][-2]["payload"]["reason"])
            st, t = s2.get(f"/api/runs/{running}/trace?channels=x")
            self.assertEqual(t["n"], run["samples"])
            st, q = s2.get(f"/api/runs/{queued}")
            self.assertEqual(q["status"], "interrupted")
            self.assertIn("SIGTERM", q["error"])
        finally:
            s2.stop()


if __name__ == "__main__":
    unittest.main(argv=[sys.argv[0]] + [a for a in sys.argv[1:] if a.startswith("-")])
