"""import hybridlearn against the CLI: the same rows for the same seeds, the schema's errors,
no leaks. Run by ctest (python.pytest) with PYTHONPATH at the build's python/ and HL_CLI set."""
import csv
import gc
import math
import os
import resource
import subprocess
import sys

import numpy as np
import pytest

import hybridlearn as hl

CLI = os.environ.get("HL_CLI", "hybridlearn")


def cli_rows(tmp_path, *args):
    out = tmp_path / "r.csv"
    subprocess.run([CLI, "train", *args, "--results", str(out)], check=True, stdout=subprocess.DEVNULL)
    with open(out) as f:
        return list(csv.DictReader(f))


def same_rows(arr, rows):
    assert len(arr) == len(rows)
    for a, r in zip(arr, rows):
        for col, text in r.items():
            if col == "wall_s":
                continue
            v = a[col]
            if isinstance(v, (float, np.floating)):
                assert (math.isnan(v) and text == "") or float(text) == v, col
            elif isinstance(v, (int, np.integer)):
                assert int(text) == v, col
            else:
                assert str(v) == text, col


def test_brockett_rows_equal_the_clis(tmp_path):
    arr = hl.train(trials=4, seed=3)
    same_rows(arr, cli_rows(tmp_path, "--trials", "4", "--seed", "3"))
    assert arr.dtype.names[:4] == ("learner", "point", "trial", "seed")
    assert (arr["periodic"] == 1).all() and (arr["greedy_rate"] > 0.5).all()


def test_small_serpent_rows_equal_the_clis(tmp_path):
    keys = dict(links=3, controllers=12, max_hits=400, eval_hits=100)
    arr = hl.train("serpent", trials=3, threads=2, **keys)
    same_rows(arr, cli_rows(tmp_path, "--system", "serpent", "--links", "3", "--controllers", "12",
                            "--max-hits", "400", "--eval-hits", "100", "--trials", "3"))


def test_sweep_from_a_dict_equals_the_toml_file(tmp_path):
    cfg = {"name": "py", "seed": 2, "trials": 3,
           "system": {"name": "brockett"},
           "learner": {"max_hits": 2000},
           "output": {"wall_time": False},
           "grid": {"learner.mode": ["value", "oriented"]}}
    toml = tmp_path / "py.toml"
    toml.write_text('name = "py"\nseed = 2\ntrials = 3\n[system]\nname = "brockett"\n[learner]\nmax_hits = 2000\n'
                    '[output]\nwall_time = false\n[grid]\n"learner.mode" = ["value", "oriented"]\n')
    a = hl.sweep(cfg, out=tmp_path / "a")
    subprocess.run([CLI, "sweep", str(toml), "--out", str(tmp_path / "b"), "--quiet"], check=True,
                   stdout=subprocess.DEVNULL)
    assert (tmp_path / "a" / "results.csv").read_bytes() == (tmp_path / "b" / "results.csv").read_bytes()
    assert len(a) == 6 and set(a["learner.mode"]) == {"value", "oriented"}


def test_sweep_without_out_leaves_no_temporary_directory(tmp_path, monkeypatch):
    import tempfile
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    rows = hl.sweep({"trials": 2, "system": {"name": "brockett"}, "learner": {"max_hits": 500}})
    assert len(rows) == 2
    assert list(tmp_path.iterdir()) == []


def test_bad_key_value_and_type_name_the_key():
    with pytest.raises(ValueError, match="alpah"):
        hl.train(alpah=0.5)
    with pytest.raises(ValueError, match="alpha"):
        hl.train(alpha=0.0)
    with pytest.raises(TypeError, match="alpha"):
        hl.train(alpha="big")
    with pytest.raises(TypeError, match="controllers"):
        hl.train(controllers=3.5)
    with pytest.raises(ValueError, match="system"):
        hl.train("nosuch")


def test_frame_is_a_dataframe_of_the_same_rows():
    import pandas as pd  # python3-pandas is in scripts/install-deps.sh
    df = hl.train(trials=2, frame=True)
    assert isinstance(df, pd.DataFrame) and list(df["seed"]) == list(hl.train(trials=2)["seed"])


def test_empty_cells_are_missing_not_numbers(tmp_path):
    # Literal mode never converges: every periodic_iterations cell is empty. A mean must skip
    # them, as pandas' own reading of the same results.csv does, never average a sentinel.
    import pandas as pd
    args = dict(mode="literal", max_hits=600, eval_hits=100)
    df = hl.train(trials=3, frame=True, **args)
    arr = hl.train(trials=3, **args)
    assert str(df["periodic_iterations"].dtype) == "Int64" and df["periodic_iterations"].isna().all()
    assert np.isnan(arr["periodic_iterations"]).all()
    out = tmp_path / "r.csv"
    subprocess.run([CLI, "train", "--mode", "literal", "--max-hits", "600", "--eval-hits", "100", "--trials", "3",
                    "--results", str(out)], check=True, stdout=subprocess.DEVNULL)
    csv_df = pd.read_csv(out)
    assert csv_df["periodic_iterations"].isna().all() and pd.isna(df["periodic_iterations"].mean())
    both = hl.train(trials=4, frame=True)  # value mode converges: counts stay exact integers
    assert (both["periodic_iterations"] == pd.read_csv(write_rows(tmp_path, 4))["periodic_iterations"]).all()


def write_rows(tmp_path, trials):
    out = tmp_path / "v.csv"
    subprocess.run([CLI, "train", "--trials", str(trials), "--results", str(out)], check=True, stdout=subprocess.DEVNULL)
    return out


def test_help_lists_every_key_with_its_default():
    doc = hl.train.__doc__
    for key in ("alpha = 0.75", "evaluate_every = 0", "links", "boundaries", "rtol"):
        assert key in doc


def test_no_leak_over_1000_calls():
    arr = hl.train(max_hits=20, eval_hits=10, eval_burn_in_hits=0)
    assert sys.getrefcount(arr) == 2  # the local and getrefcount's argument: nothing else holds it
    gc.collect()
    before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    for _ in range(1000):
        hl.train(max_hits=20, eval_hits=10, eval_burn_in_hits=0)
    gc.collect()
    grown_kb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - before
    assert grown_kb < 20 * 1024, f"resident set grew by {grown_kb} KB over 1000 calls"


def test_results_print_as_a_table_and_stay_a_structured_array():
    r = hl.train(trials=3, progress=False)
    assert isinstance(r, np.ndarray) and isinstance(r, hl.Results)
    lines = str(r).splitlines()
    assert len(lines) == 4  # the header, then one line per learner
    assert lines[0].split()[:4] == ["learner", "point", "trial", "seed"]
    assert [int(l.split()[0]) for l in lines[1:]] == [0, 1, 2]
    assert repr(r).startswith("hybridlearn.Results: 3 rows")
    assert float(r["greedy_rate"].mean()) == pytest.approx(float(np.mean([x["greedy_rate"] for x in r])))


def test_policy_file_is_the_clis_and_flies(tmp_path):
    py_path, cli_path = tmp_path / "py.json", tmp_path / "cli.json"
    hl.train(trials=2, seed=4, policy=py_path, progress=False)
    subprocess.run([CLI, "train", "--trials", "2", "--seed", "4", "--policy", str(cli_path)], check=True,
                   stdout=subprocess.DEVNULL)
    assert py_path.read_text() == cli_path.read_text()
    f = hl.fly_policy(py_path, learner=1, hits=30, fps=20)
    assert f["failure"] is None and f["columns"] == ["x_I1", "x_I2", "x_E1", "r"]
    assert f["hit_x"].shape == (31, 4) and f["x"].shape == (len(f["t"]), 4)
    assert np.allclose(f["t"], np.arange(len(f["t"])) / 20.0)
    assert np.array_equal(f["x"][0], f["hit_x"][0])  # frame 0 is the start
    assert f["t"][-1] <= f["hit_t"][-1] < f["t"][-1] + 1 / 20.0
    cli = subprocess.run([CLI, "simulate", "--policy", str(py_path), "--learner", "1", "--hits", "30", "--fps", "20"],
                         check=True, capture_output=True, text=True).stdout.splitlines()
    assert cli[0] == "frame,t,segment,boundary,controller,x_I1,x_I2,x_E1,r"
    assert len(cli) - 1 == len(f["t"])
    last = [float(v) for v in cli[-1].split(",")]
    assert last[5:] == list(f["x"][-1]) and int(last[4]) == f["controller"][-1]
    with pytest.raises(ValueError, match="holds no learner 5"):
        hl.fly_policy(py_path, learner=5)
