"""The server tells the truth about storage: a database replaced or deleted while serving, or a
read-only one, or one damaged under the server (found by the periodic quick_check), makes health
say so and writes answer 503 (not 500s, not runs "stored" nowhere); a deleted lock file does not
let a second server in (a full disk: disk_full_test.py); an interrupted suite is not
`completed` and a GET does not write its cache; events are capped and paged; the cost of one POST
is bounded (400 naming the field) and /api/limits serves the bounds."""
import os
import shutil
import sqlite3
import subprocess
import tempfile
import time
import unittest

import harness
from harness import experiment

FINAL = ("completed", "diverged", "stopped", "failed", "interrupted")


def can_mount():
    if os.geteuid() != 0:
        return False
    d = tempfile.mkdtemp(prefix="pealab-mnt-probe-")
    try:
        ok = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=1m", "tmpfs", d], capture_output=True).returncode == 0
        if ok:
            subprocess.run(["umount", d], check=True)
        return ok
    finally:
        os.rmdir(d)


MOUNT = can_mount()


class Tmpfs:
    """A small tmpfs mounted for one test (root only)."""

    def __init__(self, size):
        self.dir = tempfile.mkdtemp(prefix="pealab-tmpfs-")
        subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", self.dir], check=True)

    def remount(self, opts):
        subprocess.run(["mount", "-o", "remount," + opts, self.dir], check=True)

    def close(self):
        subprocess.run(["umount", "-l", self.dir], check=False)
        os.rmdir(self.dir)


class StorageTest(unittest.TestCase):
    def setUp(self):
        self.dir = tempfile.mkdtemp(prefix="pealab-storage-")

    def tearDown(self):
        shutil.rmtree(self.dir, ignore_errors=True)

    def test_replaced_database_degrades_health_and_refuses_writes(self):
        s = harness.Server(db_dir=self.dir, workers=1).start()
        self.addCleanup(s.stop)
        st, r = s.post("/api/runs", experiment(0.2, name="before"))
        s.wait_status(r["id"])
        st, h = s.get("/api/health")
        self.assertEqual((h["status"], h["storage"]["status"]), ("ok", "ok"))
        for k in ("free_bytes", "db_bytes", "wal_bytes", "reserve_bytes"):
            self.assertIsInstance(h["storage"][k], int, k)
        os.rename(s.db, s.db + ".old")
        shutil.copy(s.db + ".old", s.db)
        st, h = s.get("/api/health")
        self.assertEqual(h["status"], "degraded")
        self.assertIn("replaced", h["reason"])
        st, body = s.post("/api/runs", experiment(0.2, name="after"))
        self.assertEqual(st, 503, body)
        self.assertIn("replaced", body["error"])
        st, body = s.request("DELETE", f"/api/runs/{r['id']}")
        self.assertEqual(st, 503)

    def test_damage_while_serving_is_found_by_the_periodic_check(self):
        s = harness.Server(db_dir=self.dir, workers=1, extra=["--integrity-check-s", "0.5"]).start()
        self.addCleanup(s.stop)
        for i in range(5):
            st, r = s.post("/api/runs", experiment(0.2, name=f"r{i}"))
            s.wait_status(r["id"])
        st, h = s.get("/api/health")
        self.assertEqual(h["status"], "ok", h)
        self.assertTrue(h["storage"]["integrity"]["ok"])
        self.assertEqual(h["storage"]["integrity"]["every_s"], 0.5)
        self.assertIsNotNone(h["storage"]["integrity"]["checked_at"])
        # Junk over one index page, under the running server (its WAL checkpointed first, so the
        # page on disk is the page the database reads).
        with sqlite3.connect(s.db) as c:
            c.execute("PRAGMA wal_checkpoint(TRUNCATE)")
            page = c.execute("SELECT rootpage FROM sqlite_master WHERE name = 'runs_by_status'").fetchone()[0]
            size = c.execute("PRAGMA page_size").fetchone()[0]
        with open(s.db, "r+b") as f:
            f.seek((page - 1) * size)
            f.write(b"\x5a" * size)
        deadline = time.time() + 30  # a bound on waiting, not a timing assertion
        while time.time() < deadline:
            st, h = s.get("/api/health")
            if h["status"] != "ok":
                break
            time.sleep(0.2)
        self.assertEqual(h["status"], "degraded", h)
        self.assertIn("damaged", h["reason"])
        self.assertIn("quick_check", h["reason"])
        self.assertFalse(h["storage"]["integrity"]["ok"])
        self.assertTrue(h["storage"]["integrity"]["report"])
        st, body = s.post("/api/runs", experiment(0.2, name="into a damaged file"))
        self.assertEqual(st, 503, body)
        self.assertIn("damaged", body["error"])

    def test_deleted_lock_file_does_not_let_a_second_server_in(self):
        s = harness.Server(db_dir=self.dir, workers=1).start()
        self.addCleanup(s.stop)
        os.remove(s.db + ".lock")
        p = subprocess.run([harness.PEALAB, "serve", "--listen", "127.0.0.1:0", "--db", s.db],
                           capture_output=True, text=True, timeout=20)
        self.assertEqual(p.returncode, 2, p.stderr)
        self.assertIn("is in use by another pealab serve", p.stderr)

    @unittest.skipUnless(MOUNT, "needs root and tmpfs mounts (a read-only file system)")
    def test_read_only_database_says_so_and_writes_answer_503(self):
        fs = Tmpfs("32m")
        self.addCleanup(fs.close)
        s = harness.Server(db_dir=fs.dir, workers=1).start()
        st, r = s.post("/api/runs", experiment(0.2, name="stored"))
        s.wait_status(r["id"])
        self.assertEqual(s.stop(), 0)
        fs.remount("ro")
        log_dir = tempfile.mkdtemp(dir=self.dir)
        s2 = harness.Server(db_dir=fs.dir, workers=1)
        s2.log_path = os.path.join(log_dir, "server.log")  # the db directory is read-only
        # The lock file cannot be created on a read-only file system: it exists from the first run.
        s2.start()
        self.addCleanup(s2.stop)
        with open(s2.log_path) as f:
            self.assertIn("read-only", f.read())
        st, h = s2.get("/api/health")
        self.assertEqual(h["status"], "degraded")
        self.assertEqual(h["storage"]["status"], "read_only")
        self.assertIn("read-only", h["reason"])
        st, run = s2.get(f"/api/runs/{r['id']}")
        self.assertEqual((st, run["status"]), (200, "completed"))
        st, t = s2.get(f"/api/runs/{r['id']}/trace?channels=x&max_points=10")
        self.assertEqual(st, 200)
        st, body = s2.post("/api/runs", experiment(0.2))
        self.assertEqual(st, 503, body)
        self.assertIn("read-only", body["error"])

    def test_interrupted_suite_is_not_completed_and_get_does_not_write(self):
        s = harness.Server(db_dir=self.dir, workers=1).start()
        st, r = s.post("/api/suites/paper", {"gains": "paper"})
        self.assertEqual(st, 201, r)
        suite = r["id"]
        time.sleep(0.3)
        s.kill9()
        s = harness.Server(db_dir=self.dir, workers=1).start()
        self.addCleanup(s.stop)
        st, out = s.get(f"/api/suites/{suite}")
        self.assertEqual(st, 200)
        self.assertEqual(out["status"], "incomplete")
        self.assertFalse(out["claims_evaluated"])
        self.assertEqual(out["claims"], [])
        self.assertEqual(out["rows"], [])
        self.assertGreater(len(out["missing"]), 0)
        self.assertTrue(all(m["status"] == "interrupted" for m in out["missing"]), out["missing"])
        self.assertIn("not evaluated", out["error"])
        con = sqlite3.connect(f"file:{s.db}?mode=ro", uri=True)
        try:
            self.assertIsNone(con.execute("SELECT result FROM suites WHERE id = ?", (suite,)).fetchone()[0])
        finally:
            con.close()

    def test_events_capped_and_paged(self):
        s = harness.Server(db_dir=self.dir, workers=1, extra=["--max-events", "20"]).start()
        self.addCleanup(s.stop)
        st, r = s.post("/api/runs", dict(experiment(3.0, controller="pid_dob", name="flood"), pace="realtime"))
        rid = r["id"]
        s.wait_status(rid, ("running",))
        ok = 0
        for i in range(60):
            st, _ = s.request("PATCH", f"/api/runs/{rid}/params", {"kp": 0.6 + i * 1e-3})
            ok += st == 200
            time.sleep(0.02)
        self.assertGreater(ok, 30)
        s.request("POST", f"/api/runs/{rid}/stop")
        s.wait_status(rid)
        st, run = s.get(f"/api/runs/{rid}")
        params = [e for e in run["events"] if e["kind"] == "param"]
        self.assertLessEqual(len(params), 20)
        self.assertGreater(run["events_dropped"], 0)
        self.assertEqual(run["events_total"], len(run["events"]))
        # Pages of 7 from the start cover every stored event once, in order.
        seen, after = [], 0
        while True:
            st, page = s.get(f"/api/runs/{rid}/events?after={after}&limit=7")
            self.assertEqual(st, 200)
            seen += [e["id"] for e in page["events"]]
            if page["next_after"] is None:
                break
            after = page["next_after"]
        self.assertEqual(len(seen), page["total"])
        self.assertEqual(seen, sorted(seen))
        st, e = s.get(f"/api/runs/{rid}/events?limit=0")
        self.assertEqual((st, e.get("field")), (400, "limit"))

    def test_cost_bounds_name_the_field_and_limits_are_served(self):
        s = harness.Server(db_dir=self.dir, workers=1,
                           extra=["--max-work", "1e6", "--max-realtime-s", "60"]).start()
        self.addCleanup(s.stop)
        st, lim = s.get("/api/limits")
        self.assertEqual(st, 200)
        self.assertEqual(lim["max_work"]["value"], 1e6)
        self.assertEqual(lim["max_realtime_s"]["value"], 60)
        self.assertEqual(lim["max_events"]["value"], 1000)
        for k in ("max_values", "max_response_values"):
            self.assertIn(k, lim)
        st, e = s.post("/api/runs", experiment(300.0))  # 1,500,500 samples x 1 substep > 1e6
        self.assertEqual((st, e.get("field")), (400, "duration"), e)
        self.assertIn("substeps", e["error"])
        self.assertIn("1500500", e["error"])
        st, e = s.post("/api/runs", dict(experiment(120.0, dt=0.01), pace="realtime"))
        self.assertEqual((st, e.get("field")), (400, "duration"), e)
        self.assertIn("realtime", e["error"])
        st, r = s.post("/api/runs", experiment(0.2))
        self.assertEqual(st, 201, r)


if __name__ == "__main__":
    unittest.main()
