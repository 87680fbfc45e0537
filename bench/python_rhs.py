#!/usr/bin/python3
"""What a right-hand side costs when the system is written in Python, against the same system in C++.

Brockett's integrator twice: the built-in C++ system, and the same flow in numpy registered with
hybridlearn.register_system. Each call is timed by hybridlearn._time_flow on a C++ thread without
the GIL, as training calls it (the Python system takes the GIL per call). Output: Google
Benchmark's JSON layout (one entry per system and lane count, the median of 5 repetitions), so
scripts/bench-compare and docs/python.md read it like the C++ benchmarks.

  /usr/bin/python3 bench/python_rhs.py [--module-dir build/release/python] [--out FILE.json]
"""
import argparse
import json
import os
import platform
import sys

import numpy as np

LANES = (1, 64, 1024, 4096)


def brockett_twin(hl):
    class PyBrockett(hl.System):
        name = "py-brockett"
        n_internal, n_external, n_input = 2, 1, 2
        lower, upper = [-1.0, -1.0], [1.0, 1.0]
        internal_rate_is_input = True

        def flow(self, x, u, params):
            e = x[0] * u[1] - x[1] * u[0]
            return np.stack([u[0], u[1], e, e])

        def problem(self, seed):
            return hl.problem("brockett", seed)

    hl.register_system(PyBrockett(), replace=True)
    return "py-brockett"


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--module-dir", default=os.path.join(os.path.dirname(__file__), "..", "build", "release", "python"))
    ap.add_argument("--out", help="write the JSON here (default: stdout)")
    ap.add_argument("--budget", type=float, default=0.2, help="seconds per repetition (about)")
    a = ap.parse_args()
    sys.path.insert(0, a.module_dir)
    import hybridlearn as hl

    twin = brockett_twin(hl)
    benchmarks = []
    for system in ("brockett", twin):
        for lanes in LANES:
            probe = hl._time_flow(system, lanes, 20, 1)
            calls = max(20, int(a.budget / max(probe, 1e-9)))
            t = hl._time_flow(system, lanes, calls, 5)
            benchmarks.append({
                "name": f"PythonRHS/{system}/{lanes}", "run_name": f"PythonRHS/{system}/{lanes}",
                "run_type": "aggregate", "aggregate_name": "median", "repetitions": 5, "iterations": calls,
                "real_time": t * 1e9, "cpu_time": t * 1e9, "time_unit": "ns",
                "ns_per_lane": t * 1e9 / lanes})
    doc = {"context": {"executable": "bench/python_rhs.py", "host_name": platform.node(),
                       "python": sys.version.split()[0], "numpy": np.__version__},
           "benchmarks": benchmarks}
    text = json.dumps(doc, indent=2)
    if a.out:
        with open(a.out, "w") as f:
            f.write(text + "\n")
    else:
        print(text)
    by = {(b["name"].split("/")[1], int(b["name"].split("/")[2])): b["real_time"] for b in benchmarks}
    print("| lanes | C++ ns/call | Python ns/call | Python / C++ | Python ns/lane |", file=sys.stderr)
    print("|---:|---:|---:|---:|---:|", file=sys.stderr)
    for n in LANES:
        c, p = by[("brockett", n)], by[(twin, n)]
        print(f"| {n} | {c:.0f} | {p:.0f} | {p / c:.0f} | {p / n:.1f} |", file=sys.stderr)


if __name__ == "__main__":
    main()
