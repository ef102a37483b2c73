#!/usr/bin/python3
"""pealab's step loop beside the Numba reference, side by side in the same minutes.

Alternates `pealab bench --gains tuned --controller olnn_smc,open_loop` (median of its repeats)
with tests/bench/numba_step_loop.py's compiled loops (the same closed loop, without and with
fastmath; median of as many repeats), ROUNDS times, then prints the median of each over the
rounds, the ratios, the machine's load average and, first, that the Numba trace is the NumPy
loop's bit for bit. Debian's python3-numba provides Numba (hence /usr/bin/python3).

    tests/bench/step_loop_vs_numba.py [--pealab build/pealab] [--rounds 5] [--repeats 9]
        [--cpp build/tests/bench/cpp_step_loop] [--pealab-b OTHER/pealab]

--cpp adds the same loop transliterated to C++ (tests/bench/cpp_step_loop.cpp; its trace must be
the Numba loop's bit for bit) and, beside it, its -march=native -ffast-math build
(cpp_step_loop_fastmath, found next to it). --pealab-b times a second pealab build in the same
rounds (e.g. one configured with -DPEALAB_FMA=ON).
"""
import tempfile
import argparse
import os
import re
import statistics
import subprocess
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import numba_step_loop as ref  # noqa: E402


def pealab_bench(pealab, repeats):
    out = subprocess.run([pealab, "bench", "--gains", "tuned", "--controller", "olnn_smc,open_loop", "--repeats",
                          str(repeats)], check=True, capture_output=True, text=True).stdout
    wall = {m.group(1): float(m.group(2)) for m in re.finditer(r"^(\w+): (\d+) ns/step", out, re.M)}
    cpu = {m.group(1): float(m.group(2)) for m in re.finditer(r"^(\w+): .*thread CPU (\d+) ns/step", out, re.M)}
    return wall, cpu


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--pealab", default="build/pealab")
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--repeats", type=int, default=9)
    ap.add_argument("--cpp", help="cpp_step_loop binary (the same loop in C++)")
    ap.add_argument("--pealab-b", help="a second pealab build, timed in the same rounds")
    a = ap.parse_args()

    from numba import njit
    p, tau_v = ref.gains("tuned")
    D, G = ref.rk4_map(ref.DT)
    qv, qn = ref.q2_coefficients(tau_v, ref.DT), ref.q2_coefficients(p[0], ref.DT)
    n = int(round(10.0 / ref.DT))
    helpers = (ref.quantize, ref.bouc_wen, ref.sigmoids, ref.sliding_mode)

    def compiled(fastmath):
        jit = njit(fastmath=fastmath)
        return jit(ref.make_loop(False, *[jit(h) for h in helpers]))

    loops = {"numba": compiled(False), "numba fastmath": compiled(True)}
    out = np.empty((22, n))
    for f in loops.values():
        f(10, ref.DT, D, G, qv, qn, p, np.empty((22, 10)))  # compiled outside the timed region
    # The reference is a faithful NumPy loop: same trace bit for bit (first 2,000 steps).
    m = 2000
    a_np, a_nb = np.empty((22, m)), np.empty((22, m))
    ref.make_loop(True, *helpers)(m, ref.DT, D, G, qv, qn, p, a_np)
    loops["numba"](m, ref.DT, D, G, qv, qn, p, a_nb)
    same = np.array_equal(a_np.view(np.uint64), a_nb.view(np.uint64))
    print("numpy vs numba trace over %d steps x 22 channels: %s" % (m, "bit-identical" if same else "DIFFERENT"))

    cpp = {}
    tmp = tempfile.mkdtemp(prefix="step_loop_vs_numba.")
    if a.cpp:
        params = os.path.join(tmp, "params.txt")
        with open(params, "w") as f:
            f.write(" ".join(repr(float(v)) for v in [n] + list(p) + list(D.ravel()) + list(G.ravel()) + list(qv) +
                    list(qn)))
        cpp = {"cpp": a.cpp, "cpp fastmath": os.path.join(os.path.dirname(a.cpp), "cpp_step_loop_fastmath")}
        nb = np.empty((22, n))
        loops["numba"](n, ref.DT, D, G, qv, qn, p, nb)
        for name, exe in cpp.items():
            trace = os.path.join(tmp, "trace.bin")
            subprocess.run([exe, params, trace, "1"], check=True, capture_output=True)
            t = np.fromfile(trace).reshape(22, n)
            differ = np.count_nonzero(t.view(np.uint64) != nb.view(np.uint64))
            print("%s vs numba trace over %d steps x 22 channels: %s" %
                  (name, n, "bit-identical" if differ == 0 else "%d of %d values differ" % (differ, t.size)))
            if name == "cpp":
                same = same and differ == 0

    def cpp_bench(exe):
        out = subprocess.run([exe, params, os.path.join(tmp, "trace.bin"), str(a.repeats)], check=True,
                             capture_output=True, text=True).stdout
        m = re.search(r": (\d+) ns/step .*thread CPU (\d+) ns/step", out)
        return float(m.group(1)), float(m.group(2))

    # Wall-clock ns/step (what a user waits) and the thread's CPU ns/step (time.thread_time_ns, as
    # pealab bench's "thread CPU"): on a loaded machine the wall figure also counts waiting for a core.
    names = ["pealab olnn_smc", "pealab open_loop"] + (["pealab-b olnn_smc", "pealab-b open_loop"] if a.pealab_b else [])
    names += ["numba", "numba fastmath"] + list(cpp)
    rows = {k: [] for k in names}
    cpu_rows = {k: [] for k in names}
    load = []
    for r in range(a.rounds):
        load.append(os.getloadavg()[0])
        wall, cpu = pealab_bench(a.pealab, a.repeats)
        for c in ("olnn_smc", "open_loop"):
            rows["pealab " + c].append(wall[c])
            if c in cpu:
                cpu_rows["pealab " + c].append(cpu[c])
        if a.pealab_b:
            wall, cpu = pealab_bench(a.pealab_b, a.repeats)
            for c in ("olnn_smc", "open_loop"):
                rows["pealab-b " + c].append(wall[c])
                cpu_rows["pealab-b " + c].append(cpu[c])
        for name, exe in cpp.items():
            w, c = cpp_bench(exe)
            rows[name].append(w)
            cpu_rows[name].append(c)
        for name, f in loops.items():
            ns, cs = [], []
            for _ in range(a.repeats):
                c0, t0 = time.thread_time_ns(), time.perf_counter_ns()
                f(n, ref.DT, D, G, qv, qn, p, out)
                t1, c1 = time.perf_counter_ns(), time.thread_time_ns()
                ns.append((t1 - t0) / n)
                cs.append((c1 - c0) / n)
            rows[name].append(statistics.median(ns))
            cpu_rows[name].append(statistics.median(cs))
        print("round %d: wall %s | thread CPU %s" %
              (r + 1, ", ".join("%s %.0f" % (k, v[-1]) for k, v in rows.items()),
               ", ".join("%s %.0f" % (k, v[-1]) for k, v in cpu_rows.items() if v)), flush=True)
    for label, table in (("wall", rows), ("thread CPU", cpu_rows)):
        med = {k: statistics.median(v) for k, v in table.items() if v}
        if "pealab olnn_smc" not in med:
            continue
        print("%s medians over %d rounds (ns/step, 10 s of sine_1hz, tuned gains, traced): %s" %
              (label, a.rounds, ", ".join("%s %.0f" % kv for kv in med.items())))
        for pl in ("pealab", "pealab-b"):
            if pl + " olnn_smc" in med:
                print("%s: %s / %s olnn_smc: %s" % (label, "numba, numba fastmath" + (", cpp, cpp fastmath" if cpp else ""),
                      pl, ", ".join("%.2fx" % (med[k] / med[pl + " olnn_smc"])
                                    for k in ["numba", "numba fastmath"] + list(cpp))))
    print("load average %.1f-%.1f" % (min(load), max(load)))
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
