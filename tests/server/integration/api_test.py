"""REST API of the real server: create, list, get, stop, delete, traces (json, csv, mat; full and
decimated), compare, bad configs naming their field, body limit, static files, keep-alive."""
import json
import socket
import sys
import unittest

import harness
from harness import experiment


class ApiTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.s = harness.Server(workers=2).start()
        st, presets = cls.s.get("/api/presets")
        assert st == 200
        cls.preset = next(p for p in presets if p["id"] == "sine_1hz")["experiment"]
        st, r = cls.s.post("/api/runs", cls.preset)
        assert st == 201, r
        cls.done = cls.s.wait_status(r["id"])

    @classmethod
    def tearDownClass(cls):
        rc = cls.s.stop()
        cls.s.cleanup()
        assert rc == 0, rc

    def test_create_get_list_delete(self):
        run = self.done
        self.assertEqual(run["status"], "completed")
        self.assertEqual(run["scenario"], "sine_1hz")
        self.assertEqual(run["samples"], 30000)
        self.assertEqual(run["channels"][:3], ["t", "xd", "x"])
        self.assertAlmostEqual(run["metrics"]["e_rl"], 9.018, places=2)  # the open-loop table of plant-and-paper.md §5
        self.assertTrue(run["created_at"].endswith("Z"))
        st, page = self.s.get("/api/runs?scenario=sine_1hz&status=completed")
        self.assertEqual(st, 200)
        self.assertIn(run["id"], [r["id"] for r in page["runs"]])
        st, r = self.s.post("/api/runs", experiment(0.1, name="to delete"))
        self.assertEqual(st, 201)
        self.s.wait_status(r["id"])
        st, body, _ = self.s.request("DELETE", f"/api/runs/{r['id']}", raw=True)
        self.assertEqual((st, body), (204, b""))
        st, _ = self.s.get(f"/api/runs/{r['id']}")
        self.assertEqual(st, 404)

    def test_trace_json_full_and_decimated(self):
        rid = self.done["id"]
        st, full = self.s.get(f"/api/runs/{rid}/trace?channels=x,u")
        self.assertEqual(st, 200)
        self.assertEqual(full["n"], 30000)
        self.assertFalse(full["decimated"])
        self.assertEqual(list(full["columns"]), ["t", "x", "u"])
        self.assertEqual(len(full["columns"]["u"]), 30000)
        st, dec = self.s.get(f"/api/runs/{rid}/trace?channels=x&max_points=500")
        self.assertTrue(dec["decimated"])
        self.assertLessEqual(dec["n"], 500)
        self.assertEqual(dec["columns"]["t"][0], full["columns"]["t"][0])
        self.assertEqual(dec["columns"]["t"][-1], full["columns"]["t"][-1])
        self.assertEqual(max(dec["columns"]["x"]), max(full["columns"]["x"]))
        self.assertEqual(min(dec["columns"]["x"]), min(full["columns"]["x"]))
        st, win = self.s.get(f"/api/runs/{rid}/trace?channels=x&from=1&to=2")
        self.assertEqual(win["columns"]["t"][0], 1.0)
        self.assertAlmostEqual(win["columns"]["t"][-1], 2.0, places=9)
        self.assertEqual(win["n"], 5001)

    def test_trace_csv_and_mat(self):
        rid = self.done["id"]
        st, body, headers = self.s.request("GET", f"/api/runs/{rid}/trace?format=csv", raw=True)
        self.assertEqual(st, 200)
        self.assertTrue(headers["Content-Type"].startswith("text/csv"))
        self.assertIn("attachment", headers["Content-Disposition"])
        lines = body.decode().splitlines()
        comments = [l for l in lines if l.startswith("#")]
        lines = [l for l in lines if not l.startswith("#")]
        self.assertEqual(comments[0], f"# pealab run {rid}")
        self.assertEqual(lines[0], ",".join(self.done["channels"]))
        self.assertEqual(len(lines), 30001)
        st, body, _ = self.s.request("GET", f"/api/runs/{rid}/trace?format=csv&channels=x&max_points=100", raw=True)
        self.assertLessEqual(len([l for l in body.decode().splitlines() if not l.startswith("#")]), 101)
        st, body, headers = self.s.request("GET", f"/api/runs/{rid}/trace?format=mat&channels=x,u", raw=True)
        self.assertEqual(st, 200)
        self.assertTrue(body.startswith(b"MATLAB 5.0 MAT-file"))
        self.assertEqual(headers["Content-Type"], "application/x-matlab-data")

    def test_compare(self):
        st, r = self.s.post("/api/runs", experiment(0.5, name="compare me"))
        other = self.s.wait_status(r["id"])
        st, c = self.s.get(f"/api/compare?ids={self.done['id']},{other['id']}&max_points=200")
        self.assertEqual(st, 200)
        self.assertEqual([r["id"] for r in c["runs"]], [self.done["id"], other["id"]])
        rows = {row["metric"]: row for row in c["table"]["rows"]}
        self.assertEqual(rows["e_rms"]["unit"], "um")
        self.assertEqual(rows["e_rms"]["values"][str(other["id"])], other["metrics"]["e_rms"])
        for rid in (self.done["id"], other["id"]):
            tr = c["traces"][str(rid)]
            self.assertLessEqual(tr["n"], 200)
            self.assertEqual(tr["channels"], ["t", "xd", "x", "e", "u"])

    def test_bad_configs_name_the_field(self):
        cases = [
            ('{"duration": NaN}', "duration"),
            ('{"duration": Infinity}', "duration"),
            ('{"reference": {"type": "sine", "frequency": -Infinity}}', "reference.frequency"),
            ('{"duration": -5}', "duration"),
            ('{"dt": 0}', "dt"),
            ('{"duration": 1e300}', "duration"),
            ('{"duration": 100000, "dt": 0.000001}', "duration"),
            ('{"duration": "5"}', "duration"),
            ('{"backend": {"quantize": "yes"}}', "backend.quantize"),
            ('{"controller": {"type": "olnn"}}', "controller.type"),
            ('{"controller": {"type": "open_loop", "params": {"k": -1}}}', "controller.params.k"),
            ('{"controller": {"type": "open_loop", "params": {"kp": 1}}}', "controller.params.kp"),
            ('{"durration": 5}', "durration"),
            ('{"reference": {"type": "sine", "phase": 1}}', "reference.phase"),
            ('{"seed": -1}', "seed"),
            ('{"pace": "turbo"}', "pace"),
            ('{"name": 12}', "name"),
        ]
        for body, field in cases:
            with self.subTest(body=body):
                st, r = self.s.request("POST", "/api/runs", body)
                self.assertEqual(st, 400, r)
                self.assertEqual(r.get("field"), field, r)
                self.assertTrue(r["error"])
        st, r = self.s.request("POST", "/api/runs", "{")
        self.assertEqual(st, 400)
        self.assertNotIn("field", r)

    def test_body_limit(self):
        big = json.dumps({"name": "x" * (2 << 20)})
        st, r = self.s.request("POST", "/api/runs", big)
        self.assertEqual(st, 413)
        self.assertIn("larger than", r["error"])
        st, _ = self.s.get("/api/health")
        self.assertEqual(st, 200, "the server is fine after a refused body")

    def test_expect_100_continue(self):
        # What curl does for bodies over 1 KiB: headers first, the body after "100 Continue".
        body = json.dumps(self.preset, indent=12).encode()
        self.assertGreater(len(body), 1024)
        sock = socket.create_connection(("127.0.0.1", self.s.port), timeout=5)
        sock.sendall((f"POST /api/runs HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\n"
                      f"Content-Length: {len(body)}\r\nExpect: 100-continue\r\n\r\n").encode())
        first = sock.recv(4096)
        self.assertTrue(first.startswith(b"HTTP/1.1 100 Continue"), first)
        sock.sendall(body)
        rest = b""
        while b"\r\n\r\n" not in rest or not rest.rstrip().endswith(b"}"):
            rest += sock.recv(4096)
        sock.close()
        self.assertIn(b"201 Created", rest)

    def test_keep_alive_and_methods(self):
        import http.client
        conn = http.client.HTTPConnection("127.0.0.1", self.s.port, timeout=5)
        for _ in range(3):
            conn.request("GET", f"/api/runs/{self.done['id']}")
            res = conn.getresponse()
            self.assertEqual(res.status, 200)
            res.read()
        conn.request("PUT", "/api/runs")
        res = conn.getresponse()
        self.assertEqual(res.status, 405)
        res.read()
        conn.close()

    def test_stop_and_states(self):
        st, r = self.s.post("/api/runs", dict(experiment(20.0, name="long"), pace="realtime"))
        rid = r["id"]
        self.s.wait_status(rid, ("running",))
        st, d = self.s.request("DELETE", f"/api/runs/{rid}")
        self.assertEqual(st, 409)
        st, r = self.s.post(f"/api/runs/{rid}/stop")
        self.assertEqual(st, 202)
        run = self.s.wait_status(rid)
        self.assertEqual(run["status"], "stopped")
        self.assertEqual([e["kind"] for e in run["events"]].count("stop"), 1)
        st, r = self.s.post(f"/api/runs/{rid}/stop")
        self.assertEqual(st, 409)
        st, r = self.s.get("/api/runs/123456")
        self.assertEqual(st, 404)

    def test_static_files_and_openapi(self):
        st, body, h = self.s.request("GET", "/", raw=True)
        self.assertEqual(st, 200)
        self.assertTrue(h["Content-Type"].startswith("text/html"))
        st, body, h = self.s.request("GET", "/js/main.js", raw=True)
        self.assertEqual(st, 200)
        self.assertTrue(h["Content-Type"].startswith("text/javascript"))
        for path in ("/../server/CMakeLists.txt", "/%2e%2e/README.md", "/js/../../README.md", "/.git/config"):
            st, body, h = self.s.request("GET", path, raw=True)
            self.assertEqual(st, 404, path)
        st, doc = self.s.get("/api/openapi.json")
        self.assertEqual(st, 200)
        self.assertIn("/api/runs/{id}/trace", doc["paths"])

    def test_window_from_after_to_is_400_naming_to(self):
        rid = self.done["id"]
        st, r = self.s.get(f"/api/runs/{rid}/trace?from=5&to=1")
        self.assertEqual(st, 400, r)
        self.assertEqual(r["field"], "to")
        st, r = self.s.get(f"/api/compare?ids={rid}&from=3&to=1")
        self.assertEqual(st, 400, r)
        self.assertEqual(r["field"], "to")

    def test_unmeasured_runs_sort_last(self):
        # Stopped in its settle phase: no sample in the metrics window, so null figures.
        st, r = self.s.post("/api/runs", dict(experiment(0.5, name="stopped settling", settle=3.0), pace="realtime"))
        self.assertEqual(st, 201, r)
        rid = r["id"]
        self.s.wait_status(rid, ("running",))
        self.assertEqual(self.s.post(f"/api/runs/{rid}/stop")[0], 202)
        run = self.s.wait_status(rid)
        self.assertEqual(run["status"], "stopped")
        self.assertEqual(run["metrics"]["samples"], 0)
        self.assertIsNone(run["metrics"]["e_rms"])
        st, r = self.s.post("/api/runs", experiment(0.2, name="measured"))
        self.s.wait_status(r["id"])
        for key in ("e_rms", "e_rl", "e_max"):
            for sort in (key, "-" + key):
                st, page = self.s.get(f"/api/runs?sort={sort}&limit=500")
                self.assertEqual(st, 200)
                values = [(x["metrics"] or {}).get(key) for x in page["runs"]]
                measured = [v for v in values if v is not None]
                self.assertGreaterEqual(len(measured), 2)
                self.assertEqual(values[:len(measured)], measured, f"{sort}: unmeasured runs last: {values}")
                self.assertEqual(measured, sorted(measured, reverse=sort.startswith("-")), sort)
                self.assertIn(rid, [x["id"] for x in page["runs"][len(measured):]])


class ResponseLimits(unittest.TestCase):
    def test_large_trace_answers_are_413_then_narrowed(self):
        with harness.Server(extra=["--max-response-values", "25000"]) as s:
            st, r = s.post("/api/runs", experiment(1.0))  # 5500 rows x 8 channels
            rid = s.wait_status(r["id"])["id"]
            for q in ("", "&format=csv", "&format=mat", "&format=mat73"):
                st, r, h = s.request("GET", f"/api/runs/{rid}/trace?x=1{q}", raw=True)
                self.assertEqual(st, 413, q)
                err = json.loads(r)["error"]
                for hint in ("from/to", "channels", "max_points"):
                    self.assertIn(hint, err)
            for q in ("channels=x", "max_points=1000", "from=0&to=0.5&channels=x,u"):
                st, r = s.get(f"/api/runs/{rid}/trace?{q}")
                self.assertEqual(st, 200, q)
            st, r = s.post("/api/runs", experiment(1.0))
            rid2 = s.wait_status(r["id"])["id"]
            st, r = s.get(f"/api/compare?ids={rid},{rid2}&max_points=100000")
            self.assertEqual(st, 413, r)
            st, r = s.get(f"/api/compare?ids={rid},{rid2}")
            self.assertEqual(st, 200)

    def test_large_answers_are_built_two_at_a_time(self):
        import threading
        # Two large-answer threads build them; up to 16 wait in that pool's queue, more get 503.
        n = 24
        with harness.Server() as s:
            st, r = s.post("/api/runs", experiment(40.0))  # 200k rows x 8 channels: 1.6M values read per answer
            rid = s.wait_status(r["id"], timeout=60)["id"]
            results = []
            go = threading.Barrier(n)

            def fetch():
                go.wait()
                results.append(s.request("GET", f"/api/runs/{rid}/trace?max_points=1000", raw=True))

            threads = [threading.Thread(target=fetch) for _ in range(n)]
            for t in threads:
                t.start()
            for t in threads:
                t.join()
            statuses = sorted(st for st, _, _ in results)
            self.assertTrue(set(statuses) <= {200, 503}, statuses)
            self.assertGreaterEqual(statuses.count(200), 2, statuses)
            self.assertGreaterEqual(statuses.count(503), 1, statuses)
            for st, body, h in results:
                if st == 503:
                    self.assertIn("Retry-After", h)
            st, r = s.get(f"/api/runs/{rid}/trace?max_points=1000")
            self.assertEqual(st, 200, "slots come back")


if __name__ == "__main__":
    unittest.main(argv=[sys.argv[0]] + [a for a in sys.argv[1:] if a.startswith("-")])
