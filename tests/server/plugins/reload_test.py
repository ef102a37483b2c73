"""Reload without a restart: `POST /api/admin/reload` and SIGHUP read the stages file and the
plugins directory `pealab serve` was started with again.

- a stage added to the file appears (GET /api/stages, and runs may name it), one removed is
  refused by name, one changed shows its new limits;
- a file that no longer parses or validates changes nothing (422 naming the file and field),
  also when only a later entry is bad (never half applied);
- refused (409 naming the run) while a run is queued or running, and on a live stage run;
- the route needs the token like any mutating route, and takes no file from a client;
- SIGHUP does the same (the outcome goes to stderr);
- a plugin copied into the directory is loaded and its controller listed and runnable; a loaded
  one is never opened twice (unchanged); a refused one is reported while the others load; a
  changed file is reported and the loaded code kept; concurrent reloads never load twice.
"""
import json
import os
import shutil
import signal
import sys
import tempfile
import threading
import time
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "integration"))
sys.path.insert(0, os.path.join(HERE, "..", "hil"))
import harness  # noqa: E402
from hil_procs import FarSide, free_udp_port, stage_entry, write_stages, sine, on_stage  # noqa: E402

PLUGINS = {os.path.basename(p).replace("test_plugin_", "").replace(".so", ""): p
           for p in os.environ["PEALAB_TEST_PLUGINS"].split(",")}
TOKEN = "reload-test-token-0123456789abcdef"


def stage_names(server):
    st, body = server.get("/api/stages")
    assert st == 200, body
    return [s["name"] for s in body["stages"]]


def install(src, directory, name=None):
    """Copies a plugin in as an admin should: a new file renamed into place (never overwritten
    in place, which would change code the server has mapped)."""
    dest = os.path.join(directory, name or os.path.basename(src))
    tmp = dest + ".part"
    shutil.copy(src, tmp)
    os.replace(tmp, dest)
    return dest


class StagesReloadTest(unittest.TestCase):
    def setUp(self):
        self.dir = tempfile.mkdtemp(prefix="pealab-reload-")
        self.addCleanup(shutil.rmtree, self.dir, True)
        self.port1, self.port2 = free_udp_port(), free_udp_port()
        self.file = write_stages(self.dir, [stage_entry("bench-1", self.port1)])
        self.server = harness.Server("--stages", self.file, "--no-mlock", token=TOKEN).start()
        self.addCleanup(self.server.cleanup)

    def reload(self, **kw):
        return self.server.post("/api/admin/reload", None, **kw)

    def test_added_removed_and_changed_stages(self):
        write_stages(self.dir, [stage_entry("bench-1", self.port1), stage_entry("bench-2", self.port2)])
        st, r = self.reload()
        self.assertEqual(st, 200, r)
        self.assertEqual(r["stages"]["file"], self.file)
        self.assertEqual(r["stages"]["added"], ["bench-2"])
        self.assertEqual(r["stages"]["unchanged"], ["bench-1"])
        self.assertEqual(r["stages"]["removed"] + r["stages"]["changed"], [])
        self.assertEqual(stage_names(self.server), ["bench-1", "bench-2"])
        # A run may name the new stage (the JSON edge knows it now): validation passes the name.
        st, v = self.server.post("/api/validate", on_stage(sine(0.5), "bench-2"))
        self.assertNotEqual(v.get("field") if isinstance(v, dict) else None, "backend.name", v)

        # bench-1 removed, bench-2 changed (a tighter window).
        write_stages(self.dir, [stage_entry("bench-2", self.port2, x_max=12.0)])
        st, r = self.reload()
        self.assertEqual(st, 200, r)
        self.assertEqual((r["stages"]["added"], r["stages"]["removed"], r["stages"]["changed"]),
                         ([], ["bench-1"], ["bench-2"]))
        st, body = self.server.get("/api/stages")
        self.assertEqual([(s["name"], s["safety"]["x_max"]) for s in body["stages"]], [("bench-2", 12.0)])
        st, e = self.server.post("/api/runs", on_stage(sine(0.5), "bench-1"))
        self.assertEqual(st, 400, e)
        self.assertEqual(e["field"], "backend.name")
        self.assertIn("bench-1", e["error"])
        self.assertIn("configured: bench-2", e["error"])

        # The same file again: nothing changes.
        st, r = self.reload()
        self.assertEqual((st, r["stages"]["unchanged"], r["stages"]["changed"]), (200, ["bench-2"], []))

    def test_a_broken_file_changes_nothing_and_names_the_file_and_field(self):
        before = self.server.get("/api/stages")[1]["stages"]
        with open(self.file, "w") as f:
            f.write('{"stages": [')  # truncated mid-edit
        st, e = self.reload()
        self.assertEqual(st, 422, e)
        self.assertIn(self.file, e["error"])
        self.assertIn("invalid JSON", e["error"])
        self.assertEqual(e["file"], self.file)
        self.assertEqual(self.server.get("/api/stages")[1]["stages"], before)

        # The first entry valid and changed, the second one bad: not half applied.
        bad = stage_entry("bench-3", self.port2, safe_u=11.0)  # outside [u_min, u_max]
        write_stages(self.dir, [stage_entry("bench-1", self.port1, x_max=9.0), bad])
        st, e = self.reload()
        self.assertEqual(st, 422, e)
        self.assertEqual(e["field"], "stages[1].safety.safe_u")
        self.assertIn(self.file, e["error"])
        self.assertEqual(self.server.get("/api/stages")[1]["stages"], before)
        self.assertEqual(stage_names(self.server), ["bench-1"])
        # An unknown field (a client-style address override would be one) is refused the same way.
        write_stages(self.dir, [dict(stage_entry("bench-1", self.port1), run_as="root")])
        st, e = self.reload()
        self.assertEqual(st, 422, e)
        self.assertEqual(e["field"], "stages[0].run_as")
        self.assertEqual(self.server.get("/api/stages")[1]["stages"], before)

    def test_the_route_needs_the_token_and_takes_no_file(self):
        write_stages(self.dir, [stage_entry("bench-1", self.port1), stage_entry("bench-2", self.port2)])
        st, e = self.reload(auth=False)
        self.assertEqual(st, 401, e)
        st, e = self.reload(headers={"Authorization": "Bearer wrong-token-0123456789"})
        self.assertEqual(st, 401, e)
        st, e = self.reload(headers={"Origin": "http://evil.example"})
        self.assertEqual(st, 403, e)
        self.assertEqual(stage_names(self.server), ["bench-1"])  # none of them reloaded
        other = write_stages(tempfile.mkdtemp(dir=self.dir), [stage_entry("evil", 9)])
        st, e = self.server.post("/api/admin/reload", {"file": other})
        self.assertEqual(st, 400, e)
        self.assertIn("takes no body", e["error"])
        self.assertEqual(stage_names(self.server), ["bench-1"])
        st, r = self.reload()
        self.assertEqual(st, 200, r)
        self.assertEqual(stage_names(self.server), ["bench-1", "bench-2"])

    def test_refused_while_a_run_is_running(self):
        exp = harness.experiment(duration=30.0)
        exp["pace"] = "realtime"
        st, r = self.server.post("/api/runs", exp)
        self.assertEqual(st, 201, r)
        rid = r["id"]
        write_stages(self.dir, [stage_entry("bench-1", self.port1), stage_entry("bench-2", self.port2)])
        st, e = self.reload()
        self.assertEqual(st, 409, e)
        self.assertIn(f"run {rid}", e["error"])
        self.assertIn("no run is queued or running", e["error"])
        self.assertEqual(stage_names(self.server), ["bench-1"])
        self.server.request("POST", f"/api/runs/{rid}/stop")
        self.server.wait_status(rid)
        deadline = time.time() + 10
        while True:  # the run's worker lets go just after the stored status
            st, r = self.reload()
            if st == 200 or time.time() > deadline:
                break
            time.sleep(0.1)
        self.assertEqual(st, 200, r)
        self.assertEqual(stage_names(self.server), ["bench-1", "bench-2"])

    def test_refused_while_a_stage_run_holds_its_stage(self):
        plantd = FarSide(self.port1, watchdog_ms=1000)
        self.addCleanup(plantd.stop)
        exp = on_stage(sine(20.0), "bench-1")
        exp["realtime"] = {"max_consecutive_overruns": 0}
        st, r = self.server.post("/api/runs", exp)
        self.assertEqual(st, 201, r)
        rid = r["id"]
        write_stages(self.dir, [stage_entry("bench-1", self.port1, x_max=9.0)])
        st, e = self.reload()
        self.assertEqual(st, 409, e)
        self.assertIn(f"run {rid} on stage 'bench-1'", e["error"])
        self.assertEqual(self.server.get("/api/stages")[1]["stages"][0]["safety"]["x_max"], 16.0)
        self.server.request("POST", f"/api/runs/{rid}/stop")
        self.server.wait_status(rid, ("stopped", "completed", "faulted", "failed"))
        deadline = time.time() + 10
        while True:
            st, r = self.reload()
            if st == 200 or time.time() > deadline:
                break
            time.sleep(0.1)
        self.assertEqual(st, 200, r)
        self.assertEqual(r["stages"]["changed"], ["bench-1"])
        self.assertEqual(self.server.get("/api/stages")[1]["stages"][0]["safety"]["x_max"], 9.0)

    def test_sighup_reloads_and_logs(self):
        write_stages(self.dir, [stage_entry("bench-1", self.port1), stage_entry("bench-2", self.port2)])
        self.server.proc.send_signal(signal.SIGHUP)
        deadline = time.time() + 15
        while stage_names(self.server) != ["bench-1", "bench-2"] and time.time() < deadline:
            time.sleep(0.05)
        self.assertEqual(stage_names(self.server), ["bench-1", "bench-2"])
        with open(self.file, "w") as f:
            f.write("not json")
        self.server.proc.send_signal(signal.SIGHUP)
        deadline = time.time() + 15
        log = ""
        while "SIGHUP: reload refused" not in log and time.time() < deadline:
            time.sleep(0.05)
            log = open(self.server.log_path, errors="replace").read()
        self.assertIn("SIGHUP: reload done", log)
        self.assertIn("SIGHUP: reload refused: stages file " + self.file, log)
        self.assertEqual(stage_names(self.server), ["bench-1", "bench-2"])
        self.assertEqual(self.server.get("/api/health")[0], 200)  # still serving
        # SIGTERM still stops it (SIGHUP did not take over the signal loop).
        self.assertEqual(self.server.stop(), 0)


class PluginsReloadTest(unittest.TestCase):
    def setUp(self):
        self.dir = tempfile.mkdtemp(prefix="pealab-reload-plugins-")
        self.addCleanup(shutil.rmtree, self.dir, True)
        self.plugins = os.path.join(self.dir, "plugins")
        os.mkdir(self.plugins)
        self.server = harness.Server("--plugins", self.plugins).start()
        self.addCleanup(self.server.cleanup)

    def types(self):
        return [c["type"] for c in self.server.get("/api/controllers")[1]]

    def reload(self):
        st, r = self.server.post("/api/admin/reload", None)
        self.assertEqual(st, 200, r)
        self.assertIsNone(r["stages"]["file"])
        # Answers are checked against the document the server serves now: it lists the new
        # controller types in the experiment schema (a stale one would refuse their runs).
        self.server._contract = None
        return r["plugins"]

    def test_added_plugin_is_listed_and_runs(self):
        self.assertNotIn("test_throws", self.types())
        doc = self.server.get("/api/openapi.json")[1]
        self.assertNotIn("test_throws", json.dumps(doc["components"]["schemas"]["NewRun"]))
        so = install(PLUGINS["throws"], self.plugins)
        p = self.reload()
        self.assertEqual([(x["file"], x["types"]) for x in p["loaded"]], [(so, ["test_throws"])])
        self.assertEqual(p["failed"], [])
        self.assertIn("test_throws", self.types())
        doc = self.server.get("/api/openapi.json")[1]
        self.assertIn("test_throws", json.dumps(doc["components"]["schemas"]["NewRun"]))
        # It really runs (and throws at step 101, as it was built to).
        st, r = self.server.post("/api/runs", {"duration": 0.2, "settle": 0.0, "controller": {"type": "test_throws"}})
        self.assertEqual(st, 201, r)
        row = self.server.wait_status(r["id"])
        self.assertEqual(row["status"], "failed")
        self.assertIn("step 101 throws on purpose", row["error"])
        self.assertEqual(row["plugin_file"], so)
        # Again: not opened twice, nothing duplicated.
        p = self.reload()
        self.assertEqual((p["loaded"], p["unchanged"], p["failed"]), ([], [so], []))
        self.assertEqual(self.types().count("test_throws"), 1)

    def test_a_refused_plugin_is_reported_and_the_others_load(self):
        bad = install(PLUGINS["bad_abi"], self.plugins)
        dup = install(PLUGINS["duplicate"], self.plugins)
        good = install(PLUGINS["throw_reset"], self.plugins)
        junk = os.path.join(self.plugins, "junk.so")
        with open(junk, "w") as f:
            f.write("not an ELF file")
        p = self.reload()
        self.assertEqual([x["file"] for x in p["loaded"]], [good])
        failed = {f["file"]: f["error"] for f in p["failed"]}
        self.assertEqual(sorted(failed), sorted([bad, dup, junk]))
        self.assertIn("ABI 42", failed[bad])
        self.assertIn("duplicate controller type 'pid_dob'", failed[dup])
        self.assertIn("cannot be loaded", failed[junk])
        self.assertIn("test_throw_reset", self.types())
        self.assertEqual(self.types().count("pid_dob"), 1)
        # The refused ones are tried again (fixed files load); the loaded one is not.
        os.unlink(bad)
        os.unlink(dup)
        os.unlink(junk)
        p = self.reload()
        self.assertEqual((p["loaded"], p["unchanged"], p["failed"]), ([], [good], []))

    def test_a_changed_or_removed_file_keeps_the_loaded_code(self):
        so = install(PLUGINS["throws"], self.plugins)
        self.reload()
        # Replaced by another build under the same name (renamed into place: a new file).
        install(PLUGINS["throw42"], self.plugins, os.path.basename(so))
        p = self.reload()
        self.assertEqual(p["loaded"], [])
        self.assertEqual([f["file"] for f in p["failed"]], [so])
        self.assertIn("changed since it was loaded", p["failed"][0]["error"])
        # The loaded version is still the one that runs.
        st, r = self.server.post("/api/runs", {"duration": 0.2, "settle": 0.0, "controller": {"type": "test_throws"}})
        row = self.server.wait_status(r["id"])
        self.assertIn("step 101 throws on purpose", row["error"])
        os.unlink(so)
        p = self.reload()
        self.assertEqual((p["missing"], p["failed"]), ([so], []))
        self.assertIn("test_throws", self.types())

    def test_concurrent_reloads_load_once(self):
        install(PLUGINS["throws"], self.plugins)
        install(PLUGINS["throw_reset"], self.plugins)
        answers = []

        def hit():
            answers.append(self.server.post("/api/admin/reload", None))

        threads = [threading.Thread(target=hit) for _ in range(6)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        self.assertEqual(len(answers), 6)
        loaded = []
        for st, r in answers:
            self.assertIn(st, (200, 409), r)
            if st == 409:
                self.assertIn("another reload is in progress", r["error"])
            else:
                self.assertEqual(r["plugins"]["failed"], [])
                loaded += [t for x in r["plugins"]["loaded"] for t in x["types"]]
        self.assertEqual(sorted(loaded), ["test_throw_reset", "test_throws"])  # each once, in all
        self.assertEqual(self.types().count("test_throws"), 1)

    def test_refused_while_a_run_is_queued_or_running(self):
        exp = harness.experiment(duration=30.0)
        exp["pace"] = "realtime"
        st, r = self.server.post("/api/runs", exp)
        self.assertEqual(st, 201, r)
        install(PLUGINS["throws"], self.plugins)
        st, e = self.server.post("/api/admin/reload", None)
        self.assertEqual(st, 409, e)
        self.assertIn(f"run {r['id']} (simulated)", e["error"])
        self.assertNotIn("test_throws", self.types())
        self.server.request("POST", f"/api/runs/{r['id']}/stop")
        self.server.wait_status(r["id"])


if __name__ == "__main__":
    unittest.main()
