"""Processes and files of hardware-in-the-loop tests: a far side (`pealab plantd` or any binary
taking its flags, such as the C far side's host port) with its output lines collected, a stages
file, and the experiments the tests run on a stage. Python 3 standard library only."""
import json
import os
import socket
import subprocess
import threading
import time

import harness


def free_udp_port():
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


class FarSide:
    """One far side process; its output lines are collected with their arrival times.
    `command` defaults to `pealab plantd`; mode or watchdog_ms None leaves that flag out (the far
    side's own default)."""

    def __init__(self, port, mode="lockstep", watchdog_ms=100, extra=(), command=None):
        self.port = port
        cmd = list(command or [harness.PEALAB, "plantd"]) + ["--listen", f"127.0.0.1:{port}"]
        if mode is not None:
            cmd += ["--mode", mode]
        if watchdog_ms is not None:
            cmd += ["--watchdog-ms", str(watchdog_ms)]
        cmd += list(extra)
        self.proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
        harness._started.add(self.proc)
        self.lines = []  # (time.monotonic(), text)
        self.cv = threading.Condition()
        threading.Thread(target=self._drain, daemon=True).start()
        t, _ = self.wait_line(lambda l: "listening on" in l, 10)
        if t is None or self.proc.poll() is not None:
            raise RuntimeError("the far side did not start: " + "".join(t for _, t in self.lines))

    def _drain(self):
        for raw in self.proc.stdout:
            with self.cv:
                self.lines.append((time.monotonic(), raw.decode(errors="replace")))
                self.cv.notify_all()

    def wait_line(self, predicate, timeout, after=0):
        """The first line (from index `after` on) matching `predicate`: (arrival time, text), or (None, None)."""
        deadline = time.monotonic() + timeout
        with self.cv:
            while True:
                for t, line in self.lines[after:]:
                    if predicate(line):
                        return t, line
                left = deadline - time.monotonic()
                if left <= 0:
                    return None, None
                self.cv.wait(left)

    def text(self):
        with self.cv:
            return "".join(l for _, l in self.lines)

    def kill(self):
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait()

    def stop(self):
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(5)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()


def stage_entry(name, port, **safety):
    """A udp stage on loopback with the reference converters. max_lost 50 (50 ms at 1 kHz): a
    shared CI machine can stall a loop for tens of milliseconds; a dead link is still noticed."""
    s = {"u_min": 0.0, "u_max": 10.0, "max_slew": 1e6, "x_min": -1.0, "x_max": 16.0, "safe_u": 0.0,
         "ramp_time": 0.05, "max_lost": 50}
    s.update(safety)
    return {"name": name, "backend": "udp", "address": f"127.0.0.1:{port}", "safety": s}


def write_stages(directory, stages):
    path = os.path.join(directory, "stages.json")
    with open(path, "w") as f:
        json.dump({"stages": stages}, f)
    return path


def sine(duration=1.5, controller="pid_dob", **over):
    """A 1 kHz sine experiment (2 um at 1 Hz around 5 um, 0.2 s settle)."""
    e = {"name": "stage sine", "duration": duration, "settle": 0.2, "dt": 0.001, "seed": 3,
         "reference": {"type": "sine", "amplitude": 2.0, "frequency": 1.0, "offset": 5.0},
         "controller": {"type": controller, "params": {}}}
    e.update(over)
    return e


def on_stage(exp, name):
    e = dict(exp)
    e["backend"] = {"type": "stage", "name": name}
    return e
