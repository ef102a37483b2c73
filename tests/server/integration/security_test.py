"""Security defaults of the real server: token on mutating requests and WebSockets, Origin
checks, refusal to listen beyond loopback without a token, the connection limit."""
import os
import socket
import subprocess
import sys
import tempfile
import time
import unittest

import harness
from harness import experiment

TOKEN = "s3cret-token-for-the-integration-tests"


class TokenAndOrigin(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.s = harness.Server(token=TOKEN, extra=["--allow-origin", "http://localhost:5173"]).start()
        st, r = cls.s.post("/api/runs", experiment(0.1))
        assert st == 201, r
        cls.rid = r["id"]
        cls.s.wait_status(cls.rid)

    @classmethod
    def tearDownClass(cls):
        cls.s.cleanup()

    def test_mutating_requests_need_the_token(self):
        st, r = self.s.request("POST", "/api/runs", experiment(0.1), auth=False)
        self.assertEqual(st, 401)
        st, r = self.s.request("POST", "/api/runs", experiment(0.1), headers={"Authorization": "Bearer nope"})
        self.assertEqual(st, 401)
        st, r = self.s.request("DELETE", f"/api/runs/{self.rid}", auth=False)
        self.assertEqual(st, 401)
        st, r = self.s.request("PATCH", f"/api/runs/{self.rid}/params", {"k": 1}, auth=False)
        self.assertEqual(st, 401)
        st, r = self.s.request("POST", f"/api/runs/{self.rid}/stop", {}, auth=False)
        self.assertEqual(st, 401)
        st, r = self.s.request("POST", "/api/suites/paper", {}, auth=False)
        self.assertEqual(st, 401)
        st, r = self.s.get("/api/runs", auth=False)
        self.assertEqual(st, 200, "GETs of data stay open")
        st, r = self.s.post("/api/runs", experiment(0.1))
        self.assertEqual(st, 201)

    def test_websocket_needs_the_token(self):
        with self.assertRaises(harness.WebSocketError) as cm:
            self.s.ws(f"/api/runs/{self.rid}/stream")
        self.assertEqual(cm.exception.args[0], 401)
        ws = self.s.ws(f"/api/runs/{self.rid}/stream?token={TOKEN}")
        self.assertEqual(ws.recv_json()["type"], "hello")
        ws.close()
        ws = self.s.ws(f"/api/runs/{self.rid}/stream", headers={"Authorization": f"Bearer {TOKEN}"})
        self.assertEqual(ws.recv_json()["type"], "hello")
        ws.close()

    def test_the_token_never_reaches_the_log(self):
        st, _ = self.s.get(f"/api/runs?token={TOKEN}&limit=1")
        self.assertEqual(st, 200)
        ws = self.s.ws(f"/api/runs/{self.rid}/stream?token={TOKEN}")
        ws.messages()
        time.sleep(0.3)
        log = open(self.s.log_path).read()
        self.assertIn("path=/api/runs?token=***&limit=1", log)
        self.assertNotIn(TOKEN, log)

    def test_origin_checks(self):
        path = f"/api/runs/{self.rid}/stream?token={TOKEN}"
        with self.assertRaises(harness.WebSocketError) as cm:
            self.s.ws(path, headers={"Origin": "http://evil.example"})
        self.assertEqual(cm.exception.args[0], 403)
        for origin in (f"http://127.0.0.1:{self.s.port}", "http://localhost:5173"):
            ws = self.s.ws(path, headers={"Origin": origin})
            self.assertEqual(ws.recv_json()["type"], "hello")
            ws.close()
        st, r = self.s.request("POST", "/api/runs", experiment(0.1), headers={"Origin": "http://evil.example",
                                                                             "Authorization": f"Bearer {TOKEN}"})
        self.assertEqual(st, 403)
        st, body, h = self.s.request("GET", "/api/health", headers={"Origin": "http://localhost:5173"}, raw=True)
        self.assertEqual(h.get("Access-Control-Allow-Origin"), "http://localhost:5173")


class HostCheck(unittest.TestCase):
    """DNS rebinding: a page of evil.example that re-resolves to 127.0.0.1 sends Host: evil.example."""

    @classmethod
    def setUpClass(cls):
        cls.s = harness.Server(extra=["--allow-host", "lab.example", "--allow-origin", "http://dev.example:5173"]).start()

    @classmethod
    def tearDownClass(cls):
        cls.s.cleanup()

    def raw(self, head):
        with socket.create_connection(("127.0.0.1", self.s.port), timeout=10) as c:
            c.sendall(head.encode())
            out = b""
            while b"\r\n\r\n" not in out:
                chunk = c.recv(4096)
                if not chunk:
                    break
                out += chunk
            return int(out.split()[1]), out

    def test_foreign_host_is_refused(self):
        p = self.s.port
        st, r = self.s.post("/api/runs", {}, headers={"Host": f"evil.example:{p}", "Origin": f"http://evil.example:{p}"})
        self.assertEqual(st, 421, r)
        self.assertIn("evil.example", r["error"])
        for path in ("/api/runs", "/api/health", "/"):
            st, r = self.s.get(path, headers={"Host": f"evil.example:{p}"})
            self.assertEqual(st, 421, path)
        st, r = self.s.request("OPTIONS", "/api/runs", headers={"Host": "evil.example", "Origin": "http://evil.example"})
        self.assertEqual(st, 421)
        st, body = self.raw(f"GET /api/runs/1/stream HTTP/1.1\r\nHost: evil.example:{p}\r\nUpgrade: websocket\r\n"
                            f"Connection: Upgrade\r\nSec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\n"
                            f"Sec-WebSocket-Version: 13\r\nOrigin: http://evil.example:{p}\r\n\r\n")
        self.assertEqual(st, 421, body)

    def test_missing_host_on_http11_is_400(self):
        st, body = self.raw("GET /api/health HTTP/1.1\r\n\r\n")
        self.assertEqual(st, 400, body)
        st, body = self.raw("GET /api/health HTTP/1.0\r\n\r\n")
        self.assertEqual(st, 200, body)

    def test_our_hosts_work(self):
        p = self.s.port
        for host in (f"127.0.0.1:{p}", f"localhost:{p}", "localhost", f"[::1]:{p}", f"lab.example:{p}",
                     "dev.example:5173", "LOCALHOST."):
            st, r = self.s.get("/api/health", headers={"Host": host})
            self.assertEqual(st, 200, host)
        st, r = self.s.post("/api/runs", experiment(0.1), headers={"Host": f"localhost:{p}",
                                                                  "Origin": f"http://localhost:{p}"})
        self.assertEqual(st, 201, r)
        self.s.wait_status(r["id"])
        ws = self.s.ws(f"/api/runs/{r['id']}/stream", headers={"Origin": f"http://127.0.0.1:{p}"})
        self.assertEqual(ws.recv_json()["type"], "hello")
        ws.close()


class StartupRefusals(unittest.TestCase):
    def run_serve(self, *args):
        d = tempfile.mkdtemp(prefix="pealab-it-")
        p = subprocess.run([harness.PEALAB, "serve", "--db", os.path.join(d, "x.db"), *args],
                           capture_output=True, text=True, timeout=20)
        return p.returncode, p.stderr

    def test_non_loopback_without_token_is_refused(self):
        rc, err = self.run_serve("--listen", "0.0.0.0:0")
        self.assertEqual(rc, 2)
        self.assertIn("without --token-file", err)

    def test_short_or_missing_token_file(self):
        rc, err = self.run_serve("--listen", "127.0.0.1:0", "--token-file", "/nonexistent/token")
        self.assertEqual(rc, 2)
        with tempfile.NamedTemporaryFile("w", delete=False) as f:
            f.write("short\n")
        rc, err = self.run_serve("--listen", "127.0.0.1:0", "--token-file", f.name)
        self.assertEqual(rc, 2)
        self.assertIn("at least 16", err)
        os.unlink(f.name)

    def test_bad_listen(self):
        rc, err = self.run_serve("--listen", "nowhere")
        self.assertEqual(rc, 2)


class ConnectionLimit(unittest.TestCase):
    def test_beyond_the_limit_is_503(self):
        with harness.Server(extra=["--max-connections", "3"]) as s:
            held = [socket.create_connection(("127.0.0.1", s.port)) for _ in range(3)]
            time.sleep(0.2)
            extra = socket.create_connection(("127.0.0.1", s.port), timeout=5)
            extra.sendall(b"GET /api/health HTTP/1.1\r\nHost: x\r\n\r\n")
            answer = extra.recv(4096)
            self.assertTrue(answer.startswith(b"HTTP/1.1 503"), answer)
            extra.close()
            for c in held:
                c.close()
            time.sleep(0.2)
            st, r = s.get("/api/health")
            self.assertEqual(st, 200, "slots come back when connections close")


if __name__ == "__main__":
    unittest.main(argv=[sys.argv[0]] + [a for a in sys.argv[1:] if a.startswith("-")])
