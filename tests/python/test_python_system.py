"""Systems defined in Python, Ctrl-C, progress, traces and simulate(). Run by ctest (python.pytest)
with PYTHONPATH at the build's python/ and HL_CLI set."""
import csv
import os
import signal
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

import hybridlearn as hl

CLI = os.environ.get("HL_CLI", "hybridlearn")
EXAMPLES = os.path.join(os.path.dirname(__file__), "..", "..", "examples", "python")
INT_COLUMNS = ("seed", "periodic", "periodic_iterations", "learning_hits", "explore_hits", "integrator_steps",
               "rhs_evals", "corner_fallbacks", "steady", "steady_iterations")


class PyBrockett(hl.System):
    """Brockett's integrator in numpy: the C++ one's twin (systems/src/brockett.cpp)."""
    name = "py-brockett"
    n_internal, n_external, n_input = 2, 1, 2
    lower, upper = [-1.0, -1.0], [1.0, 1.0]
    internal_rate_is_input = True
    calls = 0
    widest = 0

    def flow(self, x, u, params):
        PyBrockett.calls += 1
        PyBrockett.widest = max(PyBrockett.widest, x.shape[1])
        e = x[0] * u[1] - x[1] * u[0]
        return np.stack([u[0], u[1], e, e])

    def segment(self, x0, u, params, tau):
        e = x0[0] * u[1] - x0[1] * u[0]
        return np.stack([x0[0] + u[0] * tau, x0[1] + u[1] * tau, x0[2] + e * tau, x0[3] + e * tau])

    def problem(self, seed):
        return hl.problem("brockett", seed)


hl.register_system(PyBrockett(), replace=True)


@pytest.mark.parametrize("integrator", ["dopri", "cvode", "analytic"])
def test_python_brockett_equals_its_cpp_twin(integrator):
    # numpy does the same IEEE operations in the same order as the C++ kernel (built with
    # -ffp-contract=off), so the stated tolerance is 0: every column equal.
    cpp = hl.train("brockett", trials=6, seed=5, integrator=integrator, max_hits=3000)
    py = hl.train("py-brockett", trials=6, seed=5, integrator=integrator, max_hits=3000)
    for col in INT_COLUMNS + ("greedy_rate",):
        assert np.array_equal(cpp[col], py[col], equal_nan=True), col
    assert (py["greedy_rate"] > 0.5).all()


def test_flow_is_called_once_per_rhs_for_the_whole_batch():
    PyBrockett.calls = PyBrockett.widest = 0
    r = hl.train("py-brockett", trials=16, batch=16, threads=1, integrator="dopri", max_hits=500)
    assert PyBrockett.widest == 16  # the whole batch in one call
    # Dormand-Prince: 6 stages per step (FSAL), each one call over the lanes still moving.
    assert PyBrockett.calls < r["rhs_evals"].sum() / 4


def test_views_are_read_only_and_shaped_rows_by_lanes():
    seen = {}

    class Probe(PyBrockett):
        name = "py-probe"

        def flow(self, x, u, params):
            seen["shapes"] = (x.shape, u.shape, params)
            with pytest.raises(ValueError):
                x[0, 0] = 1.0
            return super().flow(x, u, params)

    hl.register_system(Probe(), replace=True)
    hl.train("py-probe", trials=3, batch=3, integrator="dopri", max_hits=50)
    assert seen["shapes"][0][0] == 4 and seen["shapes"][1][0] == 2 and seen["shapes"][2] is None


def test_a_flow_error_reaches_python_with_its_type_and_a_bad_shape_names_the_flow():
    class Raises(PyBrockett):
        name = "py-raises"

        def flow(self, x, u, params):
            raise ZeroDivisionError("boom in flow")

    class BadShape(PyBrockett):
        name = "py-badshape"

        def flow(self, x, u, params):
            return np.zeros((3, x.shape[1]))

    hl.register_system(Raises(), replace=True)
    hl.register_system(BadShape(), replace=True)
    with pytest.raises(ZeroDivisionError, match="boom in flow"):
        hl.train("py-raises", integrator="dopri", trials=2)
    with pytest.raises(ValueError, match=r"py-badshape.flow returned an array of shape \(3, \d+\), expected \(4, \d+\)"):
        hl.train("py-badshape", integrator="dopri", trials=2)
    assert hl.train("py-brockett", integrator="dopri", trials=1)["greedy_rate"][0] > 0  # nothing left stuck


def test_registration_errors_name_the_attribute():
    class NoFlow:
        name, n_internal, n_external, n_input = "py-noflow", 2, 1, 2
        lower, upper = [-1, -1], [1, 1]

        def problem(self, seed):
            return {}

    with pytest.raises(ValueError, match="'flow'"):
        hl.register_system(NoFlow())
    with pytest.raises(ValueError, match="already registered"):
        hl.register_system(PyBrockett())
    with pytest.raises(ValueError, match="built in"):
        b = PyBrockett()
        b.name = "brockett"
        hl.register_system(b, replace=True)
    with pytest.raises(ValueError, match="lower"):
        b = PyBrockett()
        b.name, b.lower = "py-lower", [0.0]
        hl.register_system(b)

    class BadProblem(PyBrockett):
        name = "py-badproblem"

        def problem(self, seed):
            return {"controllers": np.eye(2)}

    hl.register_system(BadProblem(), replace=True)
    with pytest.raises(ValueError, match="problem: no 'normals'"):
        hl.train("py-badproblem", integrator="dopri")


def test_progress_callback_counts_up_to_the_total():
    seen = []
    hl.train(trials=12, batch=2, threads=1, progress=lambda done, total: seen.append((done, total)))
    assert seen and seen[-1] == (12, 12)
    assert all(a[0] < b[0] for a, b in zip(seen, seen[1:]))  # each count once, rising


def interrupt_after(seconds):
    timer = threading.Timer(seconds, lambda: os.kill(os.getpid(), signal.SIGINT))
    timer.start()
    return timer


def test_ctrl_c_stops_train_and_keeps_the_finished_learners():
    keys = dict(system="serpent", links=3, controllers=12, trials=400, batch=1, threads=1, seed=9, max_hits=3000)
    timer = interrupt_after(1.0)
    t0 = time.monotonic()
    with pytest.raises(KeyboardInterrupt) as info:
        hl.train(**keys)
    stopped_in = time.monotonic() - t0
    timer.join()
    e = info.value
    assert isinstance(e, hl.Interrupted) and stopped_in < 10
    kept = e.results
    assert 0 < len(kept) < 400
    # The rows kept are exactly those an uninterrupted run gives the same learners.
    full = hl.train(**dict(keys, trials=int(kept["learner"].max()) + 1))
    by_learner = {int(r["learner"]): r for r in full}
    for r in kept:
        f = by_learner[int(r["learner"])]
        assert r["learning_hits"] == f["learning_hits"] and r["failure"] == f["failure"]
        assert np.array_equal(r["greedy_rate"], f["greedy_rate"], equal_nan=True)


def test_ctrl_c_in_a_sweep_snapshots_and_resume_finishes_it(tmp_path):
    # 128 learners take about 2 s on one thread (64 took 1.07 s once the serpent's initial offsets
    # moved to (0, pi/2), so an interrupt after 1 s came too late): the interrupt lands mid-sweep.
    cfg = {"name": "py-int", "seed": 4, "trials": 128, "batch": 2, "system": {"name": "serpent", "links": 3, "controllers": 12},
           "learner": {"max_hits": 3000}, "output": {"wall_time": False}}
    timer = interrupt_after(0.5)
    with pytest.raises(hl.Interrupted) as info:
        hl.sweep(cfg, out=tmp_path / "a", threads=1)
    timer.join()
    assert info.value.out == str(tmp_path / "a") and len(info.value.results) < 128
    resumed = hl.sweep(cfg, out=tmp_path / "a", resume=True, threads=2)
    fresh = hl.sweep(cfg, out=tmp_path / "b", threads=2)
    assert (tmp_path / "a" / "results.csv").read_bytes() == (tmp_path / "b" / "results.csv").read_bytes()
    assert len(resumed) == len(fresh) == 128


def test_trace_equals_the_clis_trace_file(tmp_path):
    results, trace = hl.train(trials=2, seed=3, trace=0, max_hits=800)
    out = tmp_path / "t.csv"
    subprocess.run([CLI, "train", "--trials", "2", "--seed", "3", "--max-hits", "800", "--trace", str(out), "--results", str(tmp_path / "r.csv")], check=True, stdout=subprocess.DEVNULL)
    with open(out) as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == len(trace) > 800
    for r, t in zip(rows[::97], trace[::97]):
        assert float(r["t"]) == t["t"] and int(r["xi"]) == t["xi"] and float(r["x_E1"]) == t["x_E1"]
        assert r["phase"] == t["phase"] and (r["explore"] == "1") == t["explore"]


def test_simulate_matches_the_closed_form_and_the_cli(tmp_path):
    # Brockett from the origin: +x to the boundary at 1, then +y, -x, -y; x_E grows by x1*u2 - x2*u1.
    controls = np.array([[1.0, 0], [0, 1], [-1, 0], [0, -1]])
    s = hl.simulate("brockett", controls, integrator="analytic")
    assert s["failure"] is None
    assert np.allclose(s["t"], [0, 1, 2, 4, 6], atol=1e-12)
    assert np.allclose(s["x_I"], [[0, 0], [1, 0], [1, 1], [-1, 1], [-1, -1]], atol=1e-12)
    assert np.allclose(s["x_E"][:, 0], [0, 0, 1, 3, 5], atol=1e-12)
    path = tmp_path / "c.csv"
    path.write_text("u1,u2\n1,0\n0,1\n-1,0\n0,-1\n")
    out = subprocess.run([CLI, "simulate", "--system", "brockett", "--controls", str(path), "--integrator", "cvode"],
                         check=True, capture_output=True, text=True).stdout.splitlines()[1:]
    c = hl.simulate("brockett", controls)  # cvode, as the CLI's default
    for line, t, xe in zip(out, c["t"], c["x_E"][:, 0]):
        f = [float(v) for v in line.split(",")]
        assert f[1] == t and f[4] == xe
    with pytest.raises(ValueError, match="offsets"):
        hl.simulate("brockett", controls, offsets=[1.0, 2.0])


def test_simulate_takes_the_systems_replay_keys_as_keywords(tmp_path):
    # The serpent's replay keys (its descriptor's, as simulate --help lists them) are keywords:
    # links, drag and the per-link lists give the CLI's numbers; a key it does not take is named.
    controls = np.array([[1.0, 0.5], [-1.0, -0.5], [1.0, 0.5]])
    s = hl.simulate("serpent", controls, links=2, drag="isotropic", mass=[1.0, 2.0], coeff=0.5 * np.ones(2))
    assert s["failure"] is None and s["x_I"].shape == (4, 2)
    path = tmp_path / "g.csv"
    path.write_text("u1,u2\n1,0.5\n-1,-0.5\n1,0.5\n")
    out = subprocess.run([CLI, "simulate", "--links", "2", "--drag", "isotropic", "--mass", "1,2", "--coeff", "0.5",
                          "--controls", str(path)], check=True, capture_output=True, text=True).stdout.splitlines()
    assert out[0] == "seg,t,x,y,x_dot,y_dot"
    for line, t, xe in zip(out[1:], s["t"], s["x_E"]):
        f = [float(v) for v in line.split(",")]
        assert f[1] == t and f[2:6] == list(xe[:4])
    with pytest.raises(ValueError, match="links: not a key simulate takes for system 'brockett'"):
        hl.simulate("brockett", controls[:, :2], links=3)
    with pytest.raises(ValueError, match="simulate cannot replay controls on 'scooter'"):
        hl.simulate("scooter", controls[:, :2])


def test_system_objects_are_not_leaked_over_1000_calls():
    sys_obj = PyBrockett()
    sys_obj.name = "py-refcount"
    hl.register_system(sys_obj, replace=True)
    flow = sys_obj.flow.__func__
    before = (sys.getrefcount(sys_obj), sys.getrefcount(flow))
    for _ in range(1000):
        hl.train("py-refcount", integrator="dopri", max_hits=10, eval_hits=5, eval_burn_in_hits=0, progress=False)
    assert (sys.getrefcount(sys_obj), sys.getrefcount(flow)) == before


@pytest.mark.parametrize("script, args, expect", [
    ("fig3.py", ["--out", "{tmp}/fig3.png"], "converged after 319 iterations at 93.6 %"),
    ("custom_system.py", [], "of 256 learners converged"),
])
def test_examples_run(tmp_path, script, args, expect):
    out = subprocess.run([sys.executable, os.path.join(EXAMPLES, script)] + [a.format(tmp=tmp_path) for a in args],
                         check=True, capture_output=True, text=True).stdout
    assert expect in out
