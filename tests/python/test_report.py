"""scripts/sweep_report.py (scripts/report) on made-up sweep directories: columns come from the
header, NaN is a dash, failures are listed, bad input exits 2 naming the file, a missing or broken
manifest never stops the page. The real sweep end to end: tests/report/report_test.sh."""
import json
import os
import re
import sys

import pytest

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "..", "scripts"))
import sweep_report as sr  # noqa: E402

HEADER = ("learner,point,trial,seed,system.boundaries,status,periodic,greedy_rate,steady_iterations,"
          "new_metric,note,failure")


def make(tmp_path, rows, manifest=True, header=HEADER):
    d = tmp_path / "sweep"
    d.mkdir()
    (d / "results.csv").write_text(header + "\n" + "".join(r + "\n" for r in rows))
    if manifest:
        (d / "manifest.json").write_text(json.dumps({
            "name": "made-up", "version": "9.9", "git_commit": "abc123", "simd_target": "avx2", "threads": 2,
            "status": "complete", "config_hash": "feed", "started": "2026-01-01T00:00:00Z",
            "finished": "2026-01-01T00:02:05Z", "learners_total": len(rows), "some_new_field": "kept",
            "config": {"coords": ["system.boundaries"], "trials": 2,
                       "points": [{"system.boundaries": "4", "learner.evaluate_every": "10"},
                                  {"system.boundaries": "8", "learner.evaluate_every": "10"}]}}))
    return d


ROWS = ["0,0,0,11,4,ok,1,0.5,,7,x,",
        "1,0,1,12,4,ok,1,0.7,30,9,y,",
        "2,1,0,11,8,ok,0,0.25,,1e6,z,",
        '3,1,1,12,8,failed,0,,,,w,"controller 3: no boundary crossing, t=1.5"']


def page_of(d):
    return open(sr.write_report(str(d)), encoding="utf-8").read()


def test_fmt():
    assert sr.fmt(0.123456) == "0.1235"
    assert sr.fmt(85.8) == "85.8"
    assert sr.fmt(1674.0) == "1674"
    assert sr.fmt(11050) == "11050"
    assert sr.fmt(9999.7) == "10000"
    assert sr.fmt(1.23456e7) == "1.235e7"
    assert sr.fmt(float("nan")) == sr.DASH
    assert sr.fmt(None) == sr.DASH


def test_page(tmp_path):
    d = make(tmp_path, ROWS)
    page = page_of(d)
    assert len(re.findall(r'<tr class="point">', page)) == 2
    assert "new_<wbr>metric" in page  # a column no code names
    assert "Text columns not summarised: note" in page
    assert "0.6 <span" not in page and ">0.6<" in page  # mean of 0.5 and 0.7 (the failed row left out)
    assert "\u00b1 0.1414" in page
    assert "Failures (1)" in page and "controller 3: no boundary crossing, t=1.5" in page
    assert "2 min 5 s" in page and "abc123" in page and "some_new_field" in page
    assert 'src="data:image/png;base64,' in page
    assert not re.search(r"https?://", page)
    # point 1's steady_iterations has no value: a dash; point 0's has one of two: n=1
    assert "n=1" in page


def test_no_manifest_and_header_only(tmp_path):
    d = make(tmp_path, [], manifest=False)
    page = page_of(d)
    assert "manifest.json is missing" in page and "results.csv has no rows yet" in page
    (d / "manifest.json").write_text("{not json")
    assert "could not be read" in page_of(d)


def test_evaluations_curve(tmp_path):
    d = make(tmp_path, ROWS)
    (d / "evaluations.csv").write_text("learner,seed,hit,greedy_rate,final\n"
                                       "0,11,10,0.1,0\n0,11,20,0.4,0\n0,11,25,0.5,1\n"
                                       "1,12,10,0.3,0\n1,12,20,0.6,0\n1,12,30,0.65,0\n1,12,31,0.7,1\n")
    page = page_of(d)
    assert "Evaluation curves" in page or "evaluation during learning" in page
    assert len(re.findall(r'<img src="data:image/png;base64,', page)) == 2


def test_bad_input_exits_2(tmp_path, capsys):
    (tmp_path / "empty").mkdir()
    assert sr.main([str(tmp_path / "empty")]) == 2
    assert str(tmp_path / "empty" / "results.csv") in capsys.readouterr().err
    d = make(tmp_path, ROWS[:2] + ["2,1,0,11,8,ok"])
    assert sr.main([str(d)]) == 2
    err = capsys.readouterr().err
    assert str(d / "results.csv") in err and "malformed" in err
    (d / "results.csv").write_text('a,b\n1,"unterminated\n')
    assert sr.main([str(d), "--out", str(tmp_path / "x.html")]) == 2
    assert not (tmp_path / "x.html").exists()


def test_out_flag(tmp_path):
    d = make(tmp_path, ROWS)
    assert sr.main([str(d), "--out", str(tmp_path / "r.html")]) == 0
    assert (tmp_path / "r.html").stat().st_size > 10000
    assert not (d / "report.html").exists()


if __name__ == "__main__":
    sys.exit(pytest.main([__file__, "-q"]))
