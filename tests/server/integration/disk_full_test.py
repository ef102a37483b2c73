"""A full disk tells the truth and is recovered through the API. On small tmpfs mounts (root only:
a disk that really fills): a disk too small for the 8 MiB reserve takes no work and says why; 40
runs posted at once onto a 24 MiB disk all end in a final state (the ones that do not fit
`failed`, "disk full"), health's counts equal the stored statuses and it is `degraded` below the
reserve, the WAL stays small, and deleting runs (then a study) gives their space back until the
server takes work again."""
import json
import os
import shutil
import sqlite3
import subprocess
import tempfile
import time
import unittest

import harness
from harness import experiment

FINAL = ("completed", "diverged", "stopped", "failed", "interrupted", "faulted")
MIB = 1 << 20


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
WHY_NOT = "needs root to mount small tmpfs file systems (a disk that really fills); CI runs as root"


class Tmpfs:
    def __init__(self, size):
        self.dir = tempfile.mkdtemp(prefix="pealab-tmpfs-")
        subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", self.dir], check=True)

    def close(self):
        subprocess.run(["umount", "-l", self.dir], check=False)
        os.rmdir(self.dir)


def noisy(duration, name, controller="pid_dob"):
    """A run whose traces do not compress much (measurement noise the controller acts on): about
    0.24 MiB a second with pid_dob, 0.42 MiB with olnn_smc (its internals)."""
    return experiment(duration, controller=controller, name=name, backend={"type": "sim", "noise_std": 0.01})


def stored_statuses(s):
    st, page = s.get("/api/runs?limit=500")
    assert st == 200, page
    return {r["id"]: r for r in page["runs"]}


class DiskFullTest(unittest.TestCase):
    def setUp(self):
        self.logs = tempfile.mkdtemp(prefix="pealab-diskfull-logs-")  # never on the disk that fills
        self.addCleanup(shutil.rmtree, self.logs, True)

    def server(self, fs, workers=2):
        s = harness.Server(db_dir=fs.dir, workers=workers)
        s.log_path = os.path.join(self.logs, f"server-{time.monotonic_ns()}.log")
        s.start()
        self.addCleanup(s.stop)
        return s

    @unittest.skipUnless(MOUNT, WHY_NOT)
    def test_a_disk_that_cannot_hold_the_reserve_takes_no_work_and_says_why(self):
        fs = Tmpfs("6m")
        self.addCleanup(fs.close)
        s = self.server(fs)
        st, h = s.get("/api/health")
        self.assertEqual(st, 200)
        self.assertEqual(h["status"], "degraded", h)
        self.assertTrue(h["reason"].startswith("disk full"), h["reason"])
        self.assertIn("reserve", h["reason"])
        self.assertFalse(h["storage"]["accepts_work"])
        self.assertEqual(h["storage"]["reserve_bytes"], 0)
        self.assertEqual(h["storage"]["min_free_bytes"], 8 * MIB)
        # New work of every kind is refused with the reason; nothing is stored.
        for path, body in (("/api/runs", experiment(0.2)),
                           ("/api/suites/paper", {"gains": "paper"}),
                           ("/api/studies", {"name": "s", "base": experiment(0.1), "grid": {"seed": [1, 2]}}),
                           ("/api/gain-presets", {"name": "p", "controller": "pid_dob", "params": {}})):
            st, r = s.post(path, body)
            self.assertEqual(st, 507, (path, st, r))
            self.assertTrue(r["error"].startswith("disk full"), (path, r))
        self.assertEqual(stored_statuses(s), {})
        st, page = s.get("/api/studies")
        self.assertEqual((st, page["studies"]), (200, []))

    @unittest.skipUnless(MOUNT, WHY_NOT)
    def test_forty_runs_on_a_small_disk_end_truthfully_and_deletes_give_the_space_back(self):
        fs = Tmpfs("24m")
        self.addCleanup(fs.close)
        s = self.server(fs)
        st, h = s.get("/api/health")
        self.assertEqual((h["status"], h["storage"]["reserve_bytes"]), ("ok", 8 * MIB), h)
        accepted, refused = [], 0
        for i in range(40):
            st, r = s.post("/api/runs", noisy(2.0, f"fill {i}"))
            if st == 201:
                accepted.append(r["id"])
            else:
                self.assertEqual(st, 507, r)
                self.assertTrue(r["error"].startswith("disk full"), r)
                refused += 1
        # Every accepted run ends; none is left queued or running by anyone.
        runs = {i: s.wait_status(i, timeout=240) for i in accepted}
        for i, run in runs.items():
            self.assertIn(run["status"], FINAL, run)
        stored = stored_statuses(s)
        self.assertEqual(sorted(stored), sorted(accepted))
        self.assertFalse([r for r in stored.values() if r["status"] in ("queued", "running")])
        st, h = s.get("/api/health")
        self.assertEqual((h["queued"], h["running"]), (0, 0), h)
        failed = [r for r in stored.values() if r["status"] == "failed"]
        completed = [r for r in stored.values() if r["status"] == "completed"]
        self.assertTrue(failed or refused, "the disk never filled: the test proves nothing")
        self.assertTrue(completed, "nothing fitted at all")
        for r in failed:
            self.assertTrue((r.get("error") or "").startswith("disk full"), r)
        # Below the reserve: degraded, with the reason; the WAL did not eat the room.
        self.assertEqual(h["status"], "degraded", h)
        self.assertTrue(h["reason"].startswith("disk full"), h)
        self.assertFalse(h["storage"]["accepts_work"])
        self.assertLess(h["storage"]["wal_bytes"], 2 * MIB, h)
        st, r = s.post("/api/runs", noisy(2.0, "one more"))
        self.assertEqual(st, 507, r)
        # Deletes work on the full disk and give the space back, until work is taken again.
        before = h["storage"]
        deleted = 0
        for r in sorted(completed + failed, key=lambda r: r["id"]):
            st, body = s.request("DELETE", f"/api/runs/{r['id']}")
            self.assertEqual(st, 204, body)
            deleted += 1
            st, h = s.get("/api/health")
            if deleted == 1:
                self.assertLess(h["storage"]["db_bytes"] + h["storage"]["wal_bytes"],
                                before["db_bytes"] + before["wal_bytes"], "the delete gave nothing back")
            if h["status"] == "ok":
                break
        self.assertEqual(h["status"], "ok", h)
        self.assertTrue(h["storage"]["accepts_work"])
        self.assertEqual(h["storage"]["reserve_bytes"], 8 * MIB)
        self.assertGreaterEqual(h["storage"]["free_bytes"], 8 * MIB)  # the mark, besides the reserve
        self.assertLess(h["storage"]["wal_bytes"], 2 * MIB)
        st, r = s.post("/api/runs", noisy(0.5, "after the deletes"))
        self.assertEqual(st, 201, r)
        self.assertEqual(s.wait_status(r["id"], timeout=60)["status"], "completed")

    @unittest.skipUnless(MOUNT, WHY_NOT)
    def test_a_disk_filled_by_someone_else_mid_run_ends_every_run_and_recovers(self):
        fs = Tmpfs("32m")
        self.addCleanup(fs.close)
        s = self.server(fs, workers=1)
        ids = []
        for i in range(3):
            st, r = s.post("/api/runs", noisy(1.0, f"kept {i}"))
            self.assertEqual(st, 201, r)
            ids.append(r["id"])
        for i in ids:
            self.assertEqual(s.wait_status(i)["status"], "completed")
        # A realtime run holds the only worker, more wait behind it; then another program fills the disk.
        st, a = s.post("/api/runs", dict(noisy(1.5, "ends on a full disk"), pace="realtime"))
        queued = []
        for i in range(3):
            st, b = s.post("/api/runs", noisy(1.0, f"waits {i}"))
            self.assertEqual(st, 201, b)
            queued.append(b["id"])
        s.wait_status(a["id"], ("running",))
        filler = os.path.join(fs.dir, "filler")
        with open(filler, "wb") as f:
            try:
                while True:
                    f.write(b"\0" * (64 << 10))
                    f.flush()
            except OSError:
                pass
        for i in [a["id"]] + queued:
            run = s.wait_status(i, timeout=60)
            self.assertEqual(run["status"], "failed", run)
            self.assertTrue(run["error"].startswith("disk full"), run)
        st, h = s.get("/api/health")
        self.assertEqual((h["queued"], h["running"], h["status"]), (0, 0, "degraded"), h)
        self.assertFalse([r for r in stored_statuses(s).values() if r["status"] in ("queued", "running")])
        # A delete still works (the reserve made room for the final states and for it) ...
        st, body = s.request("DELETE", f"/api/runs/{ids[0]}")
        self.assertEqual(st, 204, body)
        st, _ = s.get(f"/api/runs/{ids[0]}")
        self.assertEqual(st, 404)
        # A restart while the disk is still full starts, says why it takes no work, and serves.
        self.assertEqual(s.stop(), 0)
        s2 = self.server(fs, workers=1)
        st, h = s2.get("/api/health")
        self.assertEqual((st, h["status"]), (200, "degraded"), h)
        self.assertIn("disk", h["reason"])
        st, page = s2.get("/api/runs?limit=500")
        self.assertEqual(st, 200, page)
        self.assertTrue(all(r["status"] in FINAL for r in page["runs"]), page)
        st, r = s2.post("/api/runs", noisy(0.3, "refused"))
        self.assertIn(st, (503, 507), r)
        # ... and once the other program's file is gone, the reserve is back and work is taken.
        s = s2
        os.remove(filler)
        st, h = s.get("/api/health")
        self.assertEqual((h["status"], h["storage"]["reserve_bytes"]), ("ok", 8 * MIB), h)
        st, r = s.post("/api/runs", noisy(0.3, "after"))
        self.assertEqual(st, 201, r)
        self.assertEqual(s.wait_status(r["id"])["status"], "completed")

    @unittest.skipUnless(MOUNT, WHY_NOT)
    def test_deleting_a_study_shrinks_the_file_and_the_wal(self):
        fs = Tmpfs("256m")
        self.addCleanup(fs.close)
        s = self.server(fs)
        used = lambda h: h["storage"]["db_bytes"] + h["storage"]["wal_bytes"]
        st, base = s.get("/api/health")
        st, study = s.post("/api/studies", {"name": "kept traces", "keep_traces": 2,
                                            "base": noisy(2.0, "p", controller="olnn_smc"),
                                            "grid": {"seed": list(range(1, 9))}})
        self.assertEqual(st, 201, study)
        deadline = time.time() + 240
        while time.time() < deadline:
            st, j = s.get(f"/api/studies/{study['id']}")
            if j["status"] not in ("running", "stopping") and all(r["status"] in FINAL for r in j["runs"]):
                break
            time.sleep(0.3)
        self.assertEqual(j["status"], "completed", j)
        self.assertEqual(sum(r["trace"] for r in j["runs"]), 4, j["runs"])  # the best and worst two
        st, h1 = s.get("/api/health")
        grown = used(h1) - used(base)
        self.assertGreater(grown, 2 * MIB, "the study's traced runs should take some room")
        st, body = s.request("DELETE", f"/api/studies/{study['id']}")
        self.assertEqual(st, 204, body)
        st, h2 = s.get("/api/health")
        self.assertLess(used(h2), used(h1) - grown // 2, (h1, h2))
        self.assertEqual(h2["storage"]["wal_bytes"], 0, h2)
        st, _ = s.get(f"/api/studies/{study['id']}")
        self.assertEqual(st, 404)
        self.assertEqual(stored_statuses(s), {})
        # The freed pages went back to the file system: nothing is left on the free list.
        con = sqlite3.connect(f"file:{s.db}?mode=ro", uri=True)
        self.assertEqual(con.execute("PRAGMA freelist_count").fetchone()[0], 0)
        con.close()


if __name__ == "__main__":
    unittest.main()
