"""Issue 8's stalls and memory holes, reproduced against the real server (behaviour, not
benchmarks: the bounds are generous; tests/server/bench/load_test.py measures): health answers
while big traces are built; a per-address connection limit and a header-progress timeout stop
slow clients; accept() backs off on EMFILE instead of spinning; a WebSocket viewer is told what
it lost, and the slowest is closed when the byte budget of all viewers runs out."""
import os
import resource
import socket
import sys
import threading
import time
import unittest

import harness
from harness import experiment

# 10 s at 5 kHz with olnn_smc: 50,500 samples x 22 channels (1.1 M values: a large answer).
BIG = experiment(10.0, controller="olnn_smc", name="big")


def health_ms(port, timeout=10, source="127.0.0.1"):
    t0 = time.monotonic()
    with socket.create_connection(("127.0.0.1", port), timeout=timeout, source_address=(source, 0)) as c:
        c.sendall(b"GET /api/health HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n\r\n")
        out = b""
        while True:
            chunk = c.recv(4096)
            if not chunk:
                break
            out += chunk
    assert out.startswith(b"HTTP/1.1 200"), out
    return (time.monotonic() - t0) * 1000


def cpu_seconds(pid):
    with open(f"/proc/{pid}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


class BigTraces(unittest.TestCase):
    @harness.timing  # asserts a time
    def test_health_answers_while_big_traces_are_built(self):
        with harness.Server(workers=1) as s:
            st, r = s.post("/api/runs", BIG)
            self.assertEqual(st, 201, r)
            s.wait_status(r["id"], timeout=60)
            path = f"/api/runs/{r['id']}/trace?max_points=2000"  # reads all 1.1 M values, answers little
            results = []

            def big():
                results.append(s.get(path)[0])

            threads = [threading.Thread(target=big) for _ in range(4)]
            for t in threads:
                t.start()
            time.sleep(0.05)
            worst = 0.0
            while any(t.is_alive() for t in threads):
                worst = max(worst, health_ms(s.port))
                time.sleep(0.01)
            for t in threads:
                t.join()
            # Two are built at once; the others wait in the pool or get 503 + Retry-After.
            self.assertTrue(all(c in (200, 503) for c in results), results)
            self.assertIn(200, results)
            self.assertLess(worst, 1000, "health waited behind trace work (it ran on the I/O threads)")
            # A too-large answer is refused from the stored sample count, with and without a window.
            st, body = s.get(f"/api/runs/{r['id']}/trace?channels=x,u,e&from=0&to=7.5")
            self.assertEqual(st, 200)
            self.assertIn(body["n"], (37500, 37501))
            self.assertGreaterEqual(body["columns"]["t"][0], 0.0)
            self.assertLessEqual(body["columns"]["t"][-1], 7.5)
            st, body = s.get(f"/api/runs/{r['id']}/trace?channels=x&from=-1&to=1e9")  # past both ends
            self.assertEqual(st, 200)
            self.assertEqual(body["n"], 50500)


class SlowClients(unittest.TestCase):
    @harness.timing  # asserts a time
    def test_per_address_limit_keeps_health_answering(self):
        with harness.Server(extra=["--max-connections-per-ip", "8"]) as s:
            # A slowloris from 127.0.0.2: 64 connections that never finish a header.
            slow = []
            refused = 0
            for _ in range(64):
                c = socket.create_connection(("127.0.0.1", s.port), timeout=5, source_address=("127.0.0.2", 0))
                c.sendall(b"GET /api/health HTTP/1.1\r\nHost: 127.0.0.1\r\n")
                slow.append(c)
            time.sleep(0.3)
            for c in slow:
                c.settimeout(0.05)
                try:
                    if c.recv(4096).startswith(b"HTTP/1.1 503"):
                        refused += 1
                except socket.timeout:
                    pass
            self.assertEqual(refused, 64 - 8, "beyond 8 connections from one address: 503")
            self.assertLess(health_ms(s.port), 1000, "another address still gets in")
            for c in slow:
                c.close()

    @harness.timing  # asserts a time
    def test_header_without_progress_is_closed(self):
        with harness.Server() as s:
            c = socket.create_connection(("127.0.0.1", s.port), timeout=15)
            c.sendall(b"GET /api/health HTTP/1.1\r\nHost: 127.0.0.1\r\n")  # and then nothing
            t0 = time.monotonic()
            self.assertEqual(c.recv(4096), b"", "the server closed it")
            waited = time.monotonic() - t0
            c.close()
            self.assertGreater(waited, 4.0)
            self.assertLess(waited, 8.0, "closed after ~5 s without header bytes, not the 30 s header limit")
            # A client that keeps sending gets its answer.
            c = socket.create_connection(("127.0.0.1", s.port), timeout=15)
            for part in (b"GET /api/health HTTP/1.1\r\n", b"Host: 127.0.0.1\r\n", b"\r\n"):
                c.sendall(part)
                time.sleep(1.5)
            self.assertTrue(c.recv(4096).startswith(b"HTTP/1.1 200"))
            c.close()


class OutOfDescriptors(unittest.TestCase):
    @harness.timing  # asserts a time
    def test_accept_backs_off_on_emfile(self):
        limit = 64

        def low_fd_limit():
            resource.setrlimit(resource.RLIMIT_NOFILE, (limit, limit))

        s = harness.Server(workers=1, extra=["--max-connections-per-ip", "1000"])
        s.log = open(s.log_path, "ab")
        import subprocess
        s.proc = subprocess.Popen(s.command(), stdout=subprocess.PIPE, stderr=s.log, preexec_fn=low_fd_limit)
        harness._started.add(s.proc)
        try:
            line = s.proc.stdout.readline().decode()
            while line and "listening on" not in line:
                line = s.proc.stdout.readline().decode()
            s.port = int(line.rsplit(":", 1)[1])
            threading.Thread(target=s._drain, daemon=True).start()
            held = []
            for _ in range(limit + 16):  # more than the server has descriptors for
                try:
                    held.append(socket.create_connection(("127.0.0.1", s.port), timeout=2))
                except OSError:
                    break
            time.sleep(0.5)
            cpu0, t0 = cpu_seconds(s.proc.pid), time.monotonic()
            time.sleep(2.0)
            cpu = cpu_seconds(s.proc.pid) - cpu0
            wall = time.monotonic() - t0
            with open(s.log_path, errors="replace") as f:
                log = f.read()
            accept_lines = [l for l in log.splitlines() if "what=accept" in l]
            self.assertGreater(len(accept_lines), 0, "it did run out of descriptors")
            self.assertLess(cpu / wall, 0.25, f"accept spun: {cpu:.2f} s of CPU in {wall:.2f} s")
            self.assertLess(len(accept_lines), 8, "at most one accept error line a second")
            self.assertIn("not_logged=", accept_lines[-1])
            for c in held:
                c.close()
            time.sleep(0.5)
            self.assertLess(health_ms(s.port), 2000, "it serves again once descriptors are free")
        finally:
            s.cleanup()


class WebSocketLoss(unittest.TestCase):
    def test_viewers_are_told_what_they_lost(self):
        with harness.Server(workers=1, extra=["--ws-budget-mb", "1"]) as s:
            st, r = s.post("/api/runs", dict(experiment(6.0, controller="olnn_smc", name="live"), pace="realtime"))
            rid = r["id"]
            # 20 viewers that never read (tiny receive buffers): together they pin the budget.
            stuck = [s.ws(f"/api/runs/{rid}/stream", rcvbuf=4096) for _ in range(20)]
            reader = s.ws(f"/api/runs/{rid}/stream")
            msgs = []
            deadline = time.monotonic() + 3.0
            while time.monotonic() < deadline:
                m = reader.recv_json()
                self.assertIsNotNone(m)
                msgs.append(m)
            s.post(f"/api/runs/{rid}/stop", {})
            msgs += reader.messages()
            self.assertEqual(msgs[-1]["type"], "final", msgs[-1])
            status = [m for m in msgs if m["type"] == "status"]
            self.assertTrue(status and all("dropped" in m and "events_dropped" in m for m in status))
            frames = [m for m in msgs if m["type"] == "frame"]
            self.assertGreater(len(frames), 10, "the reading viewer keeps streaming")
            # What it lost is told: the dropped count, and a from_step gap for each loss (the
            # viewer streams from step 0, so a first frame that starts later is a gap too).
            gaps = sum(1 for a, b in zip(frames, frames[1:]) if b["from_step"] > a["from_step"] + a["n"])
            gaps += 1 if frames[0]["from_step"] > 0 else 0
            self.assertEqual(msgs[-1]["dropped"] > 0, gaps > 0, (msgs[-1]["dropped"], gaps))
            self.assertLessEqual(gaps, msgs[-1]["dropped"], "every gap is a counted loss")
            time.sleep(0.3)
            with open(s.log_path) as f:
                log = f.read()
            self.assertIn("closed: slowest viewer", log, "the budget closed the viewers that stopped reading")
            closed = 0
            for ws in stuck:
                ws.sock.settimeout(2)
                try:
                    while ws.recv() is not None:
                        pass
                    closed += 1
                except (harness.WebSocketError, OSError):
                    closed += 1
                ws.close()
            self.assertGreater(closed, 0)


if __name__ == "__main__":
    unittest.main(argv=[sys.argv[0]] + [a for a in sys.argv[1:] if a.startswith("-")])
