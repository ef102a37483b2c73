"""Test harness for the real `pealab serve` binary: start it on a free loopback port with a
temporary database, talk HTTP (http.client) and WebSocket (a minimal RFC 6455 client below) to
it, stop it. Python 3 standard library only."""
import base64
import http.client
import json
import os
import re
import shutil
import signal
import socket
import struct
import subprocess
import tempfile
import time
import urllib.parse
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "support"))
from timing import timing  # noqa: E402,F401  (@harness.timing: tests that assert a time)

import contract

PEALAB = os.environ.get("PEALAB_BIN", "")

# Every server this process started, killed at exit whatever happened to the test.
import atexit
_started = set()


@atexit.register
def _kill_leftovers():
    for proc in list(_started):
        if proc.poll() is None:
            proc.kill()
            proc.wait()
WEB_ROOT = os.environ.get("PEALAB_WEB_ROOT", "")


class Server:
    """One `pealab serve` process. Use as a context manager, or start()/stop()."""

    def __init__(self, *args, db_dir=None, token=None, workers=2, extra=()):
        self.own_dir = db_dir is None
        self.dir = db_dir or tempfile.mkdtemp(prefix="pealab-it-")
        self.db = os.path.join(self.dir, "pealab.db")
        self.token = token
        self.args = list(args)
        self.workers = workers
        self.extra = list(extra)
        self.proc = None
        self.port = None
        self.log_path = os.path.join(self.dir, "server.log")

    def command(self):
        cmd = [PEALAB, "serve", "--listen", "127.0.0.1:0", "--db", self.db, "--workers", str(self.workers)]
        if WEB_ROOT:
            cmd += ["--web-root", WEB_ROOT]
        if self.token:
            tf = os.path.join(self.dir, "token")
            fd = os.open(tf, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)  # others may not read it
            with os.fdopen(fd, "w") as f:
                f.write(self.token + "\n")
            os.chmod(tf, 0o600)
            cmd += ["--token-file", tf]
        return cmd + self.args + self.extra

    def start(self):
        self.log = open(self.log_path, "ab")
        self.proc = subprocess.Popen(self.command(), stdout=subprocess.PIPE, stderr=self.log)
        _started.add(self.proc)
        deadline = time.time() + 20
        while time.time() < deadline:
            line = self.proc.stdout.readline().decode()
            if not line:
                break
            self.log.write(line.encode())
            m = re.search(r"listening on http://127\.0\.0\.1:(\d+)", line)
            if m:
                self.port = int(m.group(1))
                # Keep draining stdout (request logs) so the server never blocks on a full pipe.
                import threading
                threading.Thread(target=self._drain, daemon=True).start()
                return self
        self.proc.kill()
        raise RuntimeError("pealab serve did not start; log:\n" + open(self.log_path).read())

    def _drain(self):
        for line in self.proc.stdout:
            try:
                self.log.write(line)
                self.log.flush()
            except (ValueError, AttributeError):
                return

    def stop(self, sig=signal.SIGTERM, timeout=20):
        if self.proc and self.proc.poll() is None:
            self.proc.send_signal(sig)
            try:
                self.proc.wait(timeout)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        rc = self.proc.returncode if self.proc else None
        self._close_pipes()
        return rc

    def _close_pipes(self):
        if self.proc:
            if self.proc.stdout:
                self.proc.stdout.close()
            self.proc = None
        if getattr(self, "log", None):
            self.log.close()
            self.log = None

    def kill9(self):
        self.proc.kill()  # SIGKILL
        self.proc.wait()
        self._close_pipes()

    def cleanup(self):
        self.stop()
        if self.own_dir:
            shutil.rmtree(self.dir, ignore_errors=True)

    def __enter__(self):
        return self.start()

    def __exit__(self, *exc):
        self.cleanup()

    # ---- HTTP ----------------------------------------------------------------------------
    def request(self, method, path, body=None, headers=None, raw=False, auth=True):
        conn = http.client.HTTPConnection("127.0.0.1", self.port, timeout=30)
        h = dict(headers or {})
        if self.token and auth and "Authorization" not in h:
            h["Authorization"] = "Bearer " + self.token
        data = None
        if body is not None:
            data = body if isinstance(body, (bytes, str)) else json.dumps(body)
            if isinstance(data, str):
                data = data.encode()
            h.setdefault("Content-Type", "application/json")
        conn.request(method, path, body=data, headers=h)
        res = conn.getresponse()
        payload = res.read()
        conn.close()
        ctype = res.getheader("Content-Type", "")
        if raw:
            try:
                checked = json.loads(payload) if payload and ctype.startswith("application/json") else payload
            except ValueError:
                raise AssertionError(f"{method} {path}: Content-Type {ctype} but the body is not JSON: {payload[:200]}")
            self.check_contract(method, path, res.status, ctype, checked)
            return res.status, payload, dict(res.getheaders())
        parsed = json.loads(payload) if payload and ctype.startswith("application/json") else payload
        self.check_contract(method, path, res.status, ctype, parsed)
        return res.status, parsed

    def check_contract(self, method, path, status, content_type, body):
        """Every answer against the document this server serves (tests/server/integration/contract.py)."""
        if os.environ.get("PEALAB_CONTRACT", "1") == "0":
            return
        if getattr(self, "_contract", None) is None:
            conn = http.client.HTTPConnection("127.0.0.1", self.port, timeout=30)
            conn.request("GET", "/api/openapi.json")
            res = conn.getresponse()
            doc = json.loads(res.read())
            conn.close()
            self._contract = contract.Contract(doc)
        self._contract.check(method, path, status, content_type, body)

    def get(self, path, **kw):
        return self.request("GET", path, **kw)

    def post(self, path, body=None, **kw):
        return self.request("POST", path, body if body is not None else {}, **kw)

    def wait_status(self, run_id, statuses=("completed", "diverged", "stopped", "failed", "interrupted"), timeout=30,
                    interval=0.02):
        """Polls every `interval` s; each answer is checked against the document (CPU held in this
        process: tests with an in-process relay poll slowly so the relay is not starved)."""
        deadline = time.time() + timeout
        while time.time() < deadline:
            st, run = self.get(f"/api/runs/{run_id}")
            if st == 200 and run["status"] in statuses:
                return run
            time.sleep(interval)
        raise AssertionError(f"run {run_id} did not reach {statuses}: {run}")

    def ws(self, path, headers=None, rcvbuf=None):
        return WebSocket("127.0.0.1", self.port, path, headers, rcvbuf=rcvbuf)


def experiment(duration=0.5, controller="open_loop", **over):
    """A small sine experiment (settle 0.1 s, 5 kHz)."""
    e = {"name": "it sine", "duration": duration, "settle": 0.1, "dt": 0.0002, "seed": 1,
         "reference": {"type": "sine", "amplitude": 2.0, "frequency": 1.0, "offset": 5.0},
         "controller": {"type": controller, "params": {}}}
    e.update(over)
    return e


class WebSocketError(Exception):
    pass


class WebSocket:
    """A minimal blocking RFC 6455 client: text frames, close, ping/pong."""

    def __init__(self, host, port, path, headers=None, rcvbuf=None, source=None):
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        if rcvbuf:
            self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, rcvbuf)
        if source:  # a loopback address of its own (127.x.y.z), e.g. to stay under per-address limits
            self.sock.bind((source, 0))
        self.sock.settimeout(30)
        self.sock.connect((host, port))
        key = base64.b64encode(os.urandom(16)).decode()
        lines = [f"GET {path} HTTP/1.1", f"Host: {host}:{port}", "Upgrade: websocket", "Connection: Upgrade",
                 f"Sec-WebSocket-Key: {key}", "Sec-WebSocket-Version: 13"]
        for k, v in (headers or {}).items():
            lines.append(f"{k}: {v}")
        self.sock.sendall(("\r\n".join(lines) + "\r\n\r\n").encode())
        self.buf = b""
        head = self._read_until(b"\r\n\r\n")
        status_line = head.split(b"\r\n", 1)[0].decode()
        self.status = int(status_line.split()[1])
        if self.status != 101:
            # Read the refusal's JSON body.
            m = re.search(rb"content-length:\s*(\d+)", head, re.I)
            n = int(m.group(1)) if m else 0
            while len(self.buf) < n:
                self.buf += self.sock.recv(65536)
            self.refusal = json.loads(self.buf[:n]) if n else None
            self.sock.close()
            raise WebSocketError(self.status, self.refusal)
        self.closed = False

    def _read_until(self, marker):
        while marker not in self.buf:
            chunk = self.sock.recv(65536)
            if not chunk:
                raise WebSocketError("connection closed during handshake")
            self.buf += chunk
        i = self.buf.index(marker) + len(marker)
        head, self.buf = self.buf[:i], self.buf[i:]
        return head

    def _read_exact(self, n):
        while len(self.buf) < n:
            chunk = self.sock.recv(max(65536, n - len(self.buf)))
            if not chunk:
                raise WebSocketError("connection closed")
            self.buf += chunk
        out, self.buf = self.buf[:n], self.buf[n:]
        return out

    def send_text(self, text):
        data = text.encode()
        mask = os.urandom(4)
        n = len(data)
        if n < 126:
            header = struct.pack("!BB", 0x81, 0x80 | n)
        elif n < 65536:
            header = struct.pack("!BBH", 0x81, 0x80 | 126, n)
        else:
            header = struct.pack("!BBQ", 0x81, 0x80 | 127, n)
        masked = bytes(b ^ mask[i % 4] for i, b in enumerate(data))
        self.sock.sendall(header + mask + masked)

    def send_json(self, obj):
        self.send_text(json.dumps(obj))

    def recv(self):
        """The next text message (str), or None when the server closed."""
        message = b""
        while True:
            b0, b1 = self._read_exact(2)
            fin, op = b0 & 0x80, b0 & 0x0F
            n = b1 & 0x7F
            if n == 126:
                n = struct.unpack("!H", self._read_exact(2))[0]
            elif n == 127:
                n = struct.unpack("!Q", self._read_exact(8))[0]
            payload = self._read_exact(n)
            if op == 0x8:  # close
                self.closed = True
                try:
                    self.sock.sendall(struct.pack("!BB", 0x88, 0x80) + b"\0\0\0\0")
                except OSError:
                    pass
                return None
            if op == 0x9:  # ping -> pong
                mask = os.urandom(4)
                self.sock.sendall(struct.pack("!BB", 0x8A, 0x80 | len(payload)) + mask +
                                  bytes(b ^ mask[i % 4] for i, b in enumerate(payload)))
                continue
            if op == 0xA:
                continue
            message += payload
            if fin:
                return message.decode()

    def recv_json(self):
        m = self.recv()
        return None if m is None else json.loads(m)

    def messages(self):
        """Every message until the server closes."""
        out = []
        while True:
            m = self.recv_json()
            if m is None:
                self.close()
                return out
            out.append(m)

    def close(self):
        try:
            self.sock.close()
        except OSError:
            pass
