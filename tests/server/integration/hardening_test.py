"""The smaller holes of issue 8, each reproduced against the real server: two Host headers,
bodies that are not JSON, Content-Length with Transfer-Encoding, control characters in stored
strings, token files others can read (and the generated token), and a web root that must not
serve the sources next to the dashboard."""
import json
import os
import re
import socket
import stat
import subprocess
import sys
import tempfile
import unittest

import harness
from harness import experiment


def raw(port, data, timeout=5):
    """Sends raw bytes, returns (status, whole answer) of the first response."""
    with socket.create_connection(("127.0.0.1", port), timeout=timeout) as c:
        c.sendall(data if isinstance(data, bytes) else data.encode())
        out = b""
        while True:
            try:
                chunk = c.recv(65536)
            except (ConnectionResetError, socket.timeout):
                break
            if not chunk:
                break
            out += chunk
            head, sep, body = out.partition(b"\r\n\r\n")
            m = re.search(rb"content-length:\s*(\d+)", head, re.I)
            if sep and m and len(body) >= int(m.group(1)):
                break
        if not out:
            return None, out
        return int(out.split()[1]), out


class RequestFraming(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.s = harness.Server().start()

    @classmethod
    def tearDownClass(cls):
        cls.s.cleanup()

    def test_two_host_headers_are_400(self):
        st, out = raw(self.s.port, "GET /api/health HTTP/1.1\r\nHost: 127.0.0.1\r\nHost: evil.example\r\n\r\n")
        self.assertEqual(st, 400, out)
        self.assertIn(b"more than one Host", out)
        st, out = raw(self.s.port, "GET /api/health HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n")
        self.assertEqual(st, 200, out)

    def test_content_length_with_transfer_encoding_is_400(self):
        body = '{"duration": 0.1}'
        cases = {
            "CL then TE": f"Content-Length: {len(body)}\r\nTransfer-Encoding: chunked\r\n",
            "TE then CL": f"Transfer-Encoding: chunked\r\nContent-Length: {len(body)}\r\n",
            "TE gzip then CL": f"Transfer-Encoding: gzip\r\nContent-Length: {len(body)}\r\n",
            "two equal CL": f"Content-Length: {len(body)}\r\nContent-Length: {len(body)}\r\n",
            "two different CL": f"Content-Length: {len(body)}\r\nContent-Length: 3\r\n",
        }
        st, before = self.s.get("/api/runs")
        for name, headers in cases.items():
            st, out = raw(self.s.port, f"POST /api/runs HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\n"
                                       f"{headers}\r\n{body}")
            self.assertEqual(st, 400, f"{name}: {out!r}")
        # And nothing was created by any of them.
        st, runs = self.s.get("/api/runs")
        self.assertEqual(runs["total"], before["total"])

    def test_body_must_be_json(self):
        body = json.dumps(experiment(0.1))
        for ctype in (None, "application/x-www-form-urlencoded", "text/plain", "multipart/form-data; boundary=x"):
            headers = {"Content-Type": ctype} if ctype else {}
            conn_headers = dict(headers)
            st, r = self.s.request("POST", "/api/runs", body.encode(), headers=conn_headers) if ctype else \
                self._post_without_type(body)
            self.assertEqual(st, 415, (ctype, r))
            self.assertIn("application/json", r["error"])
        st, r = self.s.request("POST", "/api/runs", body, headers={"Content-Type": "Application/JSON; charset=utf-8"})
        self.assertEqual(st, 201, r)
        rid = r["id"]
        st, r = self.s.request("PATCH", f"/api/runs/{rid}/params", b'{"k": 1}', headers={"Content-Type": "text/plain"})
        self.assertEqual(st, 415, r)
        # A POST without a body needs no type (stop).
        self.s.wait_status(rid)
        st, out = raw(self.s.port, f"POST /api/runs/{rid}/stop HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Length: 0\r\n\r\n")
        self.assertEqual(st, 409, out)  # already ended: not a 415

    def _post_without_type(self, body):
        st, out = raw(self.s.port, f"POST /api/runs HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Length: {len(body)}\r\n\r\n{body}")
        return st, json.loads(out.partition(b"\r\n\r\n")[2])

    def test_control_characters_in_names_are_400(self):
        for bad in ("a\u0000b", "line\nforged", "esc\u001b[31m", "del\u007f"):
            st, r = self.s.post("/api/runs", experiment(0.1, name=bad))
            self.assertEqual(st, 400, (bad, r))
            self.assertEqual(r["field"], "name")
            self.assertIn("control character", r["error"])
        st, r = self.s.post("/api/runs", experiment(0.1, scenario="x\u0000"))
        self.assertEqual(st, 400, r)
        self.assertEqual(r["field"], "scenario")
        st, r = self.s.post("/api/runs", experiment(0.1, name="ünïcode ok – µm"))
        self.assertEqual(st, 201, r)

    def test_a_controller_type_that_is_not_a_string_is_400_naming_it_with_a_preset_too(self):
        # With a preset the type names whose gains to look up: it is checked there as the parser does.
        for bad in (2, [1], {"a": 1}, True):
            for ctl in ({"type": bad}, {"type": bad, "preset": "paper"}):
                body = dict(experiment(0.1), controller=ctl)
                st, r = self.s.post("/api/runs", body)
                self.assertEqual((st, r.get("field")), (400, "controller.type"), (ctl, r))
                self.assertIn("expected a string", r["error"])
                st, v = self.s.post("/api/validate", body)
                self.assertEqual((st, v["ok"], v.get("field")), (200, False, "controller.type"), (ctl, v))

    def test_a_key_given_twice_is_400_naming_it(self):
        before = self.s.get("/api/runs")[1]["total"]
        for raw_body, field in ((b'{"name": "a", "duration": 0.1, "duration": 5}', "duration"),
                                (b'{"duration": 0.1, "controller": {"type": "pid_dob", "type": "asmc"}}', "controller.type")):
            st, r = self.s.request("POST", "/api/runs", raw_body, headers={"Content-Type": "application/json"})
            self.assertEqual((st, r.get("field")), (400, field), r)
            self.assertIn("duplicate key", r["error"])
        self.assertEqual(self.s.get("/api/runs")[1]["total"], before, "nothing was queued")

    def test_control_characters_in_study_and_preset_names_are_400_with_the_message_whole(self):
        spec = {"base": experiment(0.1), "grid": {"seed": [1]}}
        before = self.s.get("/api/studies")[1]["studies"]
        for bad in ("a\u0000b", "esc\u001b[31m", "cr\rforged"):
            st, r = self.s.post("/api/studies", dict(spec, name=bad))
            self.assertEqual((st, r.get("field")), (400, "name"), (bad, r))
            self.assertIn("control character", r["error"])
        st, r = self.s.get("/api/studies")
        self.assertEqual(r["studies"], before, "no study was stored")
        # A preset or tune-job name: refused naming it, the name shown escaped, not cut at the NUL.
        st, r = self.s.post("/api/gain-presets", {"name": "ab\u0000cd", "controller": "pid_dob", "params": {}})
        self.assertEqual((st, r.get("field")), (400, "name"), r)
        self.assertIn('"ab\\u0000cd" is not a preset name', r["error"])

    def test_web_root_serves_only_the_dashboard(self):
        if not harness.WEB_ROOT:
            self.skipTest("PEALAB_WEB_ROOT is not set: no web root to check")
        for path in ("/CMakeLists.txt", "/package.json", "/package-lock.json", "/vendor.cmake",
                     "/node_modules/uplot/package.json"):
            st, _ = self.s.get(path)
            self.assertEqual(st, 404, path)
        for path in ("/", "/index.html", "/js/api.js", "/css/app.css", "/favicon.svg"):
            st, _ = self.s.get(path)
            self.assertEqual(st, 200, path)


class TokenFile(unittest.TestCase):
    def serve(self, *args, timeout=10):
        d = tempfile.mkdtemp(prefix="pealab-it-")
        return subprocess.run([harness.PEALAB, "serve", "--listen", "127.0.0.1:0", "--db", os.path.join(d, "x.db"), *args],
                              capture_output=True, text=True, timeout=timeout)

    def test_token_file_readable_by_others_is_refused(self):
        d = tempfile.mkdtemp(prefix="pealab-it-")
        tf = os.path.join(d, "token")
        with open(tf, "w") as f:
            f.write("a-long-enough-token-for-the-test\n")
        for mode in (0o644, 0o640, 0o604):
            os.chmod(tf, mode)
            p = self.serve("--token-file", tf)
            self.assertEqual(p.returncode, 2, p.stderr)
            self.assertIn("chmod 600", p.stderr)
            self.assertIn("%04o" % mode, p.stderr)

    def test_generated_token_is_private_and_shown_once(self):
        d = tempfile.mkdtemp(prefix="pealab-it-")
        tf = os.path.join(d, "sub", "token")
        s = harness.Server(extra=["--token-file", tf, "--generate-token"])
        s.start()
        s.log.flush()
        try:
            with open(tf) as f:
                token = f.read().strip()
            self.assertRegex(token, r"^[0-9a-f]{64}$")
            self.assertEqual(stat.S_IMODE(os.stat(tf).st_mode), 0o600)
            with open(s.log_path) as f:
                self.assertIn(token, f.read(), "printed once at the first start")
            st, _ = s.post("/api/runs", experiment(0.1), auth=False)
            self.assertEqual(st, 401)
            st, _ = s.request("POST", "/api/runs", experiment(0.1), headers={"Authorization": "Bearer " + token})
            self.assertEqual(st, 201)
        finally:
            s.cleanup()
        # A second start keeps the token and does not print it again.
        s2 = harness.Server(extra=["--token-file", tf, "--generate-token"])
        s2.start()
        s2.log.flush()
        try:
            with open(tf) as f:
                self.assertEqual(f.read().strip(), token)
            with open(s2.log_path) as f:
                self.assertNotIn(token, f.read())
        finally:
            s2.cleanup()
        p = self.serve("--generate-token")
        self.assertEqual(p.returncode, 2)
        self.assertIn("--token-file", p.stderr)


if __name__ == "__main__":
    unittest.main(argv=[sys.argv[0]] + [a for a in sys.argv[1:] if a.startswith("-")])
