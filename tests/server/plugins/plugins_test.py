"""Plugin loading: `pealab run --plugin` and `pealab serve --plugins DIR` refuse bad plugins with a
message naming the file; a plugin that throws in step ends its run as `failed` with the reason
while the server keeps serving; stored runs record the plugin file and its SHA-256."""
import hashlib
import json
import os
import shutil
import subprocess
import sys
import tempfile
import unittest

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "integration"))
import harness  # noqa: E402

PEALAB = os.environ["PEALAB_BIN"]
PLUGINS = {os.path.basename(p).replace("test_plugin_", "").replace(".so", ""): p
           for p in os.environ["PEALAB_TEST_PLUGINS"].split(",")}


def config(controller, **params):
    return {"name": "plugin test", "duration": 0.2, "settle": 0.0,
            "reference": {"type": "sine", "amplitude": 1.0, "frequency": 1.0, "offset": 5.0},
            "controller": {"type": controller, "params": params}}


def run_cli(*args, stdin=None):
    return subprocess.run([PEALAB, "run", *args], input=stdin, capture_output=True, text=True, timeout=60)


class CliTest(unittest.TestCase):
    def refused(self, kind, words):
        r = run_cli("--plugin", PLUGINS[kind], "-", stdin=json.dumps(config("open_loop")))
        self.assertEqual(r.returncode, 2, r.stderr)
        self.assertIn(PLUGINS[kind], r.stderr)  # names the file
        for w in words:
            self.assertIn(w, r.stderr)

    def test_wrong_abi_is_refused(self):
        self.refused("bad_abi", ["ABI 42", "rebuild"])

    def test_missing_entry_point_is_refused(self):
        self.refused("no_entry", ["no entry point", "pealab_plugin_entry"])

    def test_duplicate_type_is_refused(self):
        self.refused("duplicate", ["duplicate controller type 'pid_dob'", "built-in"])

    def test_schema_that_does_not_validate_is_refused(self):
        self.refused("bad_schema", ["test_throws.params.gain", "default 50"])

    def test_not_a_library_is_refused(self):
        d = tempfile.mkdtemp()
        bogus = os.path.join(d, "bogus.so")
        with open(bogus, "w") as f:
            f.write("not an ELF file")
        r = run_cli("--plugin", bogus, "-", stdin=json.dumps(config("open_loop")))
        self.assertEqual(r.returncode, 2)
        self.assertIn(bogus, r.stderr)
        self.assertIn("cannot be loaded", r.stderr)
        shutil.rmtree(d)

    def test_throw_in_step_fails_the_run_with_the_reason(self):
        r = run_cli("--plugin", PLUGINS["throws"], "-", stdin=json.dumps(config("test_throws")))
        self.assertEqual(r.returncode, 1, r.stderr)
        out = json.loads(r.stdout)
        self.assertEqual(out["status"], "failed", r.stdout)
        self.assertIn("threw in step: step 101 throws on purpose", out["reason"])
        self.assertEqual(out["steps"], 100)
        self.assertEqual(out["plugin_sha256"], hashlib.sha256(open(PLUGINS["throws"], "rb").read()).hexdigest())

    def test_throw_in_reset_fails_the_run_with_the_reason(self):
        r = run_cli("--plugin", PLUGINS["throw_reset"], "-", stdin=json.dumps(config("test_throw_reset")))
        self.assertEqual(r.returncode, 1, r.stderr)
        out = json.loads(r.stdout)
        self.assertEqual(out["status"], "failed")
        self.assertIn("threw in reset: reset refuses on purpose", out["reason"])

    def test_two_plugins_and_a_positional_config(self):
        cfg = tempfile.NamedTemporaryFile("w", suffix=".json", delete=False)
        json.dump(config("test_throw_reset"), cfg)
        cfg.close()
        r = run_cli("--plugin", PLUGINS["throws"], "--plugin", PLUGINS["throw_reset"], cfg.name)
        os.unlink(cfg.name)
        self.assertIn("reset refuses on purpose", json.loads(r.stdout)["reason"])

    def test_plugin_params_are_checked_like_built_ins(self):
        r = run_cli("--plugin", PLUGINS["throws"], "-", stdin=json.dumps(config("test_throws", gain=11)))
        self.assertEqual(r.returncode, 2)
        self.assertIn("controller.params.gain", r.stderr)


class ServeTest(unittest.TestCase):
    def test_refused_plugin_stops_the_server_naming_the_file(self):
        d = tempfile.mkdtemp()
        shutil.copy(PLUGINS["bad_abi"], d)
        r = subprocess.run([PEALAB, "serve", "--listen", "127.0.0.1:0", "--db", os.path.join(d, "x.db"),
                            "--plugins", d], capture_output=True, text=True, timeout=30)
        self.assertEqual(r.returncode, 2)
        self.assertIn(os.path.join(d, "test_plugin_bad_abi.so"), r.stderr)
        shutil.rmtree(d)

    def test_throwing_plugin_fails_its_run_and_the_server_keeps_serving(self):
        d = tempfile.mkdtemp()
        shutil.copy(PLUGINS["throws"], d)
        so = os.path.join(d, "test_plugin_throws.so")
        with harness.Server(extra=["--plugins", d]) as s:
            ctrls = s.get("/api/controllers")[1]
            entry = next(c for c in ctrls if c["type"] == "test_throws")
            self.assertEqual(entry["plugin"]["file"], so)
            digest = hashlib.sha256(open(so, "rb").read()).hexdigest()
            self.assertEqual(entry["plugin"]["sha256"], digest)
            self.assertEqual(entry["signals"][0]["name"], "count")
            status, body = s.post("/api/runs", config("test_throws"))
            self.assertEqual(status, 201, body)
            row = s.wait_status(body["id"])
            self.assertEqual(row["status"], "failed")
            self.assertIn("threw in step: step 101 throws on purpose", row["error"])
            self.assertEqual(row["plugin_file"], so)
            self.assertEqual(row["plugin_sha256"], digest)
            # Still serving: a built-in run completes afterwards, with no plugin recorded.
            status, body = s.post("/api/runs", config("pid_dob"))
            self.assertEqual(status, 201)
            row = s.wait_status(body["id"])
            self.assertEqual(row["status"], "completed")
            self.assertIsNone(row["plugin_file"])
            self.assertEqual(s.get("/api/health")[0], 200)
        shutil.rmtree(d, ignore_errors=True)


class LiveRuleTest(unittest.TestCase):
    """Cross-field rules hold for live tuning too: the core checks the current values with the
    change applied, for PATCH and the WebSocket `set` alike (issue 9's u_max symptom)."""

    def test_u_max_below_u_min_is_refused_live(self):
        with harness.Server() as s:
            cfg = config("pid_dob")
            cfg.update(duration=3.0, pace="realtime")
            status, body = s.post("/api/runs", cfg)
            self.assertEqual(status, 201, body)
            rid = body["id"]
            ws = s.ws(f"/api/runs/{rid}/stream")
            errors, acks, sent = [], [], False
            while len(errors) + len(acks) < 3:
                m = ws.recv_json()
                if m is None:
                    break
                if m["type"] == "frame" and not sent:
                    st, patched = s.request("PATCH", f"/api/runs/{rid}/params", {"u_max": -1})
                    self.assertEqual(st, 400, patched)
                    self.assertEqual(patched["field"], "u_max")
                    self.assertIn("greater than u_min", patched["error"])
                    ws.send_json({"set": {"u_max": -1}})
                    ws.send_json({"set": {"u_min": 20}})  # above the current u_max = 10
                    ws.send_json({"set": {"u_max": 9.5}})  # fine
                    sent = True
                elif m["type"] == "error":
                    errors.append(m)
                elif m["type"] == "ack":
                    acks.append(m)
            ws.close()
            self.assertEqual(sorted(e["field"] for e in errors), ["u_max", "u_max"])
            self.assertEqual([a["applied"] for a in acks], [{"u_max": 9.5}])
            s.request("POST", f"/api/runs/{rid}/stop")
            run = s.wait_status(rid)
            stored = [e["payload"] for e in run["events"] if e["kind"] == "param"]
            self.assertEqual(stored, [{"name": "u_max", "value": 9.5, "old": 10.0}])


if __name__ == "__main__":
    unittest.main()
