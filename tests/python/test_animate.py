"""python/animate.py and scripts/animate: a learned policy's flight as an animation (issue 24).

Pure Python (no `import hybridlearn`): /usr/bin/python3 -m pytest -q tests/python/test_animate.py.
The CLI tests train with `hybridlearn train --policy` and fly with `hybridlearn simulate --policy`;
the CLI is $HL_CLI (set by ctest's python.pytest), else build/release/hybridlearn; without one they
skip. The rest use synthetic policies and frames made here."""
import importlib.util
import json
import math
import os
import shutil
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest
from PIL import Image

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
SCRIPT = os.path.join(ROOT, "scripts", "animate")
_spec = importlib.util.spec_from_file_location("hybridlearn_animate", os.path.join(ROOT, "python", "animate.py"))
animate = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(animate)


def find_cli():
    cli = os.environ.get("HL_CLI") or os.path.join(ROOT, "build", "release", "hybridlearn")
    return cli if os.path.isfile(cli) and os.access(cli, os.X_OK) else None


CLI = find_cli()
needs_cli = pytest.mark.skipif(CLI is None, reason="no hybridlearn CLI (set HL_CLI or build build/release)")


# --------------------------------------------------------------------------------------------
# Synthetic fixtures: the policy file and frames CSV of the spec.


def synthetic_policy(system, links=5):
    if system == "brockett":
        n_i = n_u = 2
        eta, k = 4, 32
        normals = [[math.cos(2 * math.pi * i / eta), math.sin(2 * math.pi * i / eta)] for i in range(eta)]
        offsets, centre = [0.8] * eta, [0.0, 0.0]
        controllers = [[math.cos(2 * math.pi * j / k), math.sin(2 * math.pi * j / k)] for j in range(k)]
        settings = {"system.name": "brockett", "system.boundaries": eta, "system.controllers": k}
    elif system == "serpent":
        n_i = n_u = links
        eta, k = 2 * links, 21 * links
        normals = [[(1.0 if s == 0 else -1.0) if j == i else 0.0 for j in range(links)]
                   for i in range(links) for s in (0, 1)]
        offsets, centre = [0.7] * eta, [0.0] * links
        controllers = np.random.default_rng(1).uniform(-1, 1, (k, n_u)).tolist()
        settings = {"system.name": "serpent", "system.links": links, "system.length": 1.0}
    else:
        n_i = n_u = 2
        eta, k = 4, 8
        normals = [[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [0.0, -1.0]]
        offsets, centre = [0.5, 0.3, 0.5, 0.3], [1.1, 0.8]
        w = math.pi / 3
        controllers = [[w, 0], [w, w], [0, w], [-w, w], [-w, 0], [-w, -w], [0, -w], [w, -w]]
        settings = {"system.name": "scooter", "system.direction": "forward"}
    return {"learner": 0, "seed": 1, "system": system, "greedy_rate": 0.4, "settings": settings, "eta": eta, "k": k,
            "n_internal": n_i, "n_input": n_u, "centre": centre, "normals": normals, "offsets": offsets,
            "controllers": controllers, "q": [[0.0] * k for _ in range(eta + 1)],
            "greedy": [1 + i % k for i in range(eta + 1)]}


def write_policy(path, *learners):
    with open(path, "w") as f:
        json.dump({"format": "hybridlearn-policy", "version": 1, "learners": list(learners)}, f)
    return str(path)


def synthetic_frames(system, n=40, fps=10.0, links=5):
    t = np.arange(n) / fps
    segment = 1 + (t // 1.0).astype(int)
    cols = {"frame": np.arange(n), "t": t, "segment": segment, "boundary": (segment - 1) % 4,
            "controller": 1 + segment % 8}
    if system == "brockett":
        xi, xe = [0.8 * np.cos(t), 0.8 * np.sin(t)], [0.64 * t]
    elif system == "serpent":
        xi = [0.5 * np.sin(t - 0.8 * j) for j in range(links)]
        xe = [0.3 * t, 0.1 * np.sin(t), 0.3 + 0 * t, 0.1 * np.cos(t)]
    else:
        xi, xe = [1.1 + 0.5 * np.sin(t), 0.8 + 0.5 * np.cos(t)], [0.03 * t]
    cols.update({f"x_I{i}": v for i, v in enumerate(xi, 1)})
    cols.update({f"x_E{i}": v for i, v in enumerate(xe, 1)})
    cols["r"] = xe[0]
    return pd.DataFrame(cols).to_csv(index=False, float_format="%.12g")


def gif_frames(path):
    """The GIF's frame count and its first and last frames as RGB arrays."""
    with Image.open(path) as im:
        n = im.n_frames
        im.seek(0)
        first = np.asarray(im.convert("RGB"))
        im.seek(n - 1)
        last = np.asarray(im.convert("RGB"))
    return n, first, last


# --------------------------------------------------------------------------------------------
# Geometry against closed forms


def test_serpent_joints_straight_body_trails_along_minus_x():
    j = animate.serpent_joints(np.zeros(7), 2.5, -1.0, 0.5)
    expected = np.column_stack([2.5 - 0.5 * np.arange(8), np.full(8, -1.0)])
    np.testing.assert_allclose(j, expected, atol=1e-15)


def test_serpent_joints_closed_forms():
    # A quarter turn at the first joint: the whole body hangs along -y.
    j = animate.serpent_joints([math.pi / 2, 0, 0], 0.0, 0.0, 2.0)
    np.testing.assert_allclose(j, [[0, 0], [0, -2], [0, -4], [0, -6]], atol=1e-12)
    # Relative angles: +pi/2 then +pi/2 turns link 2 to phi = 2 pi (+x), then -pi/2 to 3 pi/2 (-y).
    j = animate.serpent_joints([math.pi / 2, math.pi / 2, -math.pi / 2], 1.0, 1.0, [1.0, 2.0, 3.0])
    np.testing.assert_allclose(j, [[1, 1], [1, 0], [3, 0], [3, -3]], atol=1e-12)
    # A zigzag a, -a, a, ...: every odd link at phi = pi + a, every even one at pi; N = 4, l = 1.
    a = 0.3
    j = animate.serpent_joints([a, -a, a, -a], 0.0, 0.0, 1.0)
    np.testing.assert_allclose(j[-1], [-2 - 2 * math.cos(a), -2 * math.sin(a)], atol=1e-12)
    # Every link has length l whatever the angles.
    theta = np.random.default_rng(3).uniform(-3, 3, 15)
    np.testing.assert_allclose(np.linalg.norm(np.diff(animate.serpent_joints(theta, 0, 0, 0.7), axis=0), axis=1), 0.7)


def test_scooter_pose_stands_on_both_tips():
    g = animate.scooter_geometry({})
    assert g == animate.SCOOTER_DEFAULTS
    for tf, tb in [(0.2, 0.2), (1.1, 0.8), (2.0, 1.4), (0.2, 1.4), (2.0, 0.2)]:
        pose = animate.scooter_pose(tf, tb, 0.05, g)
        np.testing.assert_allclose(pose["tips"][:, 1], 0.0, atol=1e-13)
        np.testing.assert_allclose(np.linalg.norm(pose["tips"] - pose["hinges"], axis=1),
                                   [g["front_length"], g["back_length"]], rtol=1e-12)
        assert pose["com"][0] == 0.05 and (pose["hinges"][:, 1] > 0).all()
        assert pose["tips"][1, 0] < pose["com"][0] < pose["tips"][0, 0]
        np.testing.assert_allclose(np.linalg.norm(pose["hinges"][0] - pose["hinges"][1]),
                                   g["front_mount"] + g["back_mount"], rtol=1e-12)
    # A symmetric robot with equal angles stands level; with the front appendage steeper, nose up.
    sym = dict(g, front_mount=0.1, back_mount=0.1, front_length=0.05, back_length=0.05)
    assert abs(animate.scooter_pitch(0.9, 0.9, sym)) < 1e-15
    assert animate.scooter_pitch(1.2, 0.9, sym) > 0
    # Settings keys override the defaults.
    assert animate.scooter_geometry({"scooter.front_length": 0.07})["front_length"] == 0.07


def test_brockett_boundary_lines_lie_on_their_hyperplanes():
    for normal, offset, centre in [([1, 0], 0.8, [0, 0]), ([0.6, 0.8], -0.3, [0.1, 0.2]), ([0, -2], 0.5, [0, 0])]:
        seg = animate.boundary_segment(normal, offset, centre)
        np.testing.assert_allclose((seg - centre) @ np.asarray(normal, float), offset, atol=1e-12)
        assert np.linalg.norm(seg[1] - seg[0]) > 2


# --------------------------------------------------------------------------------------------
# Reading


def test_read_policy_and_its_errors(tmp_path):
    path = write_policy(tmp_path / "p.json", synthetic_policy("serpent"), dict(synthetic_policy("brockett"), learner=3))
    p = animate.read_policy(path, learner=3)
    assert p["system"] == "brockett" and p["normals"].shape == (4, 2) and p["controllers"].shape == (32, 2)
    assert animate.read_policy(path)["normals"].shape == (10, 5)
    with pytest.raises(ValueError, match="no learner 7.*0, 3"):
        animate.read_policy(path, learner=7)
    (tmp_path / "bad.json").write_text('{"format": "something-else"}')
    with pytest.raises(ValueError, match="bad.json.*not a policy file"):
        animate.read_policy(tmp_path / "bad.json")
    (tmp_path / "trunc.json").write_text('{"format": ')
    with pytest.raises(ValueError, match="trunc.json: not JSON"):
        animate.read_policy(tmp_path / "trunc.json")
    with pytest.raises(ValueError, match="missing.json"):
        animate.read_policy(tmp_path / "missing.json")
    broken = synthetic_policy("brockett")
    del broken["greedy"]
    with pytest.raises(ValueError, match="lacks greedy"):
        animate.read_policy(write_policy(tmp_path / "g.json", broken))


def test_read_frames_from_text_or_file_and_its_errors(tmp_path):
    text = synthetic_frames("serpent", n=5)
    df = animate.read_frames(text)
    assert len(df) == 5 and animate.internal_columns(df) == [f"x_I{i}" for i in range(1, 6)]
    assert animate.external_columns(df) == ["x_E1", "x_E2", "x_E3", "x_E4"]
    (tmp_path / "f.csv").write_text(text)
    assert animate.read_frames(tmp_path / "f.csv").equals(df)
    with pytest.raises(ValueError, match="f2.csv: header"):
        (tmp_path / "f2.csv").write_text("frame,t,x_I1,r\n0,0,0,0\n")
        animate.read_frames(tmp_path / "f2.csv")
    with pytest.raises(ValueError, match="no frames"):
        animate.read_frames(text.splitlines()[0] + "\n")
    with pytest.raises(ValueError, match="not a finite number"):
        animate.read_frames(text.replace("\n0,", "\nnan,", 1))
    with pytest.raises(ValueError, match="nowhere.csv"):
        animate.read_frames(tmp_path / "nowhere.csv")


# --------------------------------------------------------------------------------------------
# Drawing and writing, synthetic


@pytest.mark.parametrize("system", ["brockett", "serpent", "scooter"])
def test_synthetic_gif_has_the_frames_and_moves(tmp_path, system):
    policy = animate.read_policy(write_policy(tmp_path / "p.json", synthetic_policy(system)))
    anim = animate.animate(policy, animate.read_frames(synthetic_frames(system, n=30)), max_frames=5, dpi=40)
    assert list(anim.rows) == [0, 7, 14, 22, 29]  # evenly, first and last kept
    out = animate.save(anim, tmp_path / "a.gif")
    n, first, last = gif_frames(out)
    assert n == 5 and first.shape == last.shape and (first != last).any()


def test_drawn_serpent_body_is_the_closed_form(tmp_path):
    policy = animate.read_policy(write_policy(tmp_path / "p.json", synthetic_policy("serpent")))
    frames = animate.read_frames(synthetic_frames("serpent", n=12))
    anim = animate.animate(policy, frames, max_frames=4)
    anim.draw_frame(2)
    row = frames.iloc[anim.rows[2]]
    theta = row[animate.internal_columns(frames)].to_numpy(float)
    body = np.column_stack(anim.artists["body"].get_data())
    np.testing.assert_allclose(body, animate.serpent_joints(theta, row.x_E1, row.x_E2, 1.0))
    # ... and the same closed form as a straight body when theta = 0.
    frames.loc[:, animate.internal_columns(frames)] = 0.0
    anim = animate.animate(policy, frames, max_frames=4)
    anim.draw_frame(3)
    body = np.column_stack(anim.artists["body"].get_data())
    row = frames.iloc[-1]
    np.testing.assert_allclose(body[:, 0], row.x_E1 - np.arange(6))
    np.testing.assert_allclose(body[:, 1], row.x_E2)
    ax = anim.artists["body"].axes
    assert ax.get_aspect() == 1.0 and ax.get_xlim()[0] < body[:, 0].min() and ax.get_xlim()[1] > body[:, 0].max()


@pytest.mark.parametrize("camera", ["page", "follow", "fixed"])
def test_the_camera_keeps_the_whole_body_in_view(tmp_path, camera):
    policy = animate.read_policy(write_policy(tmp_path / "p.json", synthetic_policy("serpent")))
    frames = animate.read_frames(synthetic_frames("serpent", n=200))
    frames["x_E1"] *= 10  # 60 body lengths in 20 s: many pages
    anim = animate.animate(policy, frames, max_frames=200, camera=camera)
    ax = anim.artists["body"].axes
    views = set()
    for i in range(len(anim.rows)):
        anim.draw_frame(i)
        body = np.column_stack(anim.artists["body"].get_data())
        (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
        assert (x0 < body[:, 0]).all() and (body[:, 0] < x1).all() and (y0 < body[:, 1]).all() and (body[:, 1] < y1).all()
        views.add((x0, y0))
    assert len(views) == {"fixed": 1, "follow": 200}.get(camera, len(views))
    if camera == "page":
        assert 5 < len(views) < 40


def test_gif_frames_are_the_drawn_frames(tmp_path):
    # Frames after the first store only their changed pixels (a transparent index elsewhere):
    # composited, each must be the picture drawn, up to the 64-colour palette.
    policy = animate.read_policy(write_policy(tmp_path / "p.json", synthetic_policy("serpent")))
    anim = animate.animate(policy, synthetic_frames("serpent", n=20), max_frames=5, dpi=40)
    animate.save(anim, tmp_path / "a.gif")
    with Image.open(tmp_path / "a.gif") as im:
        assert im.n_frames == 5
        for i in range(5):
            im.seek(i)
            got = np.asarray(im.convert("RGB"), dtype=int)
            fig = anim.draw_frame(i)
            fig.canvas.draw()
            drawn = np.asarray(fig.canvas.buffer_rgba())[:, :, :3].astype(int)
            assert got.shape == drawn.shape
            assert (np.abs(got - drawn).max(axis=2) > 64).mean() < 1e-3, i


def test_frames_that_do_not_fit_the_policy_are_refused(tmp_path):
    policy = animate.read_policy(write_policy(tmp_path / "p.json", synthetic_policy("brockett")))
    with pytest.raises(ValueError, match="5 internal columns.*n_internal = 2"):
        animate.animate(policy, synthetic_frames("serpent", n=4))


def test_notebook_display_and_formats(tmp_path, monkeypatch):
    policy = animate.read_policy(write_policy(tmp_path / "p.json", synthetic_policy("brockett")))
    anim = animate.animate(policy, synthetic_frames("brockett", n=6), max_frames=2, dpi=30)
    assert isinstance(anim, animate.FuncAnimation)
    assert "<script" in anim._repr_html_()
    with pytest.raises(ValueError, match="use .gif or .mp4"):
        animate.save(anim, tmp_path / "a.avi")
    if shutil.which("ffmpeg"):
        out = animate.save(anim, tmp_path / "a.mp4")
        assert os.path.getsize(out) > 0
    monkeypatch.setattr(animate.shutil, "which", lambda name: None)
    with pytest.raises(RuntimeError, match="needs ffmpeg.*Debian package ffmpeg"):
        animate.save(anim, tmp_path / "b.mp4")
    png = animate.save_frame(anim, tmp_path / "f.png", 0)
    with Image.open(png) as im:
        assert im.size == (270, 126)  # 9 x 4.2 inches at 30 dpi


def test_mp4_goes_through_ffmpeg(tmp_path, monkeypatch):
    # A stand-in ffmpeg on PATH: it records its arguments and how many bytes of raw frames it got.
    fake = tmp_path / "bin" / "ffmpeg"
    fake.parent.mkdir()
    fake.write_text('#!/bin/sh\nfor a; do out="$a"; done\necho "$@" > "$out.args"\nwc -c > "$out"\n')
    fake.chmod(0o755)
    monkeypatch.setenv("PATH", f"{fake.parent}{os.pathsep}{os.environ.get('PATH', '')}")
    policy = animate.read_policy(write_policy(tmp_path / "p.json", synthetic_policy("scooter")))
    anim = animate.animate(policy, synthetic_frames("scooter", n=6), max_frames=3, dpi=30)
    out = animate.save(anim, tmp_path / "a.mp4", fps=12)
    args = (tmp_path / "a.mp4.args").read_text().split()
    assert args[args.index("-r") + 1] == "12.0" and args[args.index("-pix_fmt", args.index("-i")) + 1] == "yuv420p"
    assert int(open(out).read()) == 3 * 270 * 114 * 4  # 3 RGBA frames of 9 x 3.8 inches at 30 dpi


def run_script(*args):
    return subprocess.run([sys.executable, SCRIPT, *map(str, args)], capture_output=True, text=True)


def test_script_from_a_frames_file_and_its_bad_input(tmp_path):
    policy = write_policy(tmp_path / "p.json", synthetic_policy("scooter"))
    (tmp_path / "f.csv").write_text(synthetic_frames("scooter", n=8))
    r = run_script(policy, "-o", tmp_path / "a.gif", "--frames", tmp_path / "f.csv", "--max-frames", 3, "--dpi", 30,
                   "--frame-png", tmp_path / "f.png")
    assert r.returncode == 0, r.stderr
    assert gif_frames(tmp_path / "a.gif")[0] == 3 and (tmp_path / "f.png").stat().st_size > 0
    for args, culprit in [((tmp_path / "nope.json", "-o", tmp_path / "a.gif", "--frames", tmp_path / "f.csv"), "nope.json"),
                          ((policy, "-o", tmp_path / "a.avi", "--frames", tmp_path / "f.csv"), "-o"),
                          ((policy, "-o", tmp_path / "a.gif", "--frames", tmp_path / "none.csv"), "none.csv"),
                          ((policy, "-o", tmp_path / "a.gif", "--frames", policy), "p.json: header"),
                          ((policy, "-o", tmp_path / "a.gif", "--learner", 4, "--frames", tmp_path / "f.csv"), "--learner 4"),
                          ((policy, "-o", tmp_path / "a.gif", "--hits", 0), "--hits"),
                          ((policy, "-o", tmp_path / "a.gif", "--cli", tmp_path / "no-cli"), "--cli"),
                          ((policy, "-o", tmp_path / "no" / "a.gif", "--frames", tmp_path / "f.csv"), "-o")]:
        r = run_script(*args)
        assert r.returncode == 2 and culprit in r.stderr, (args, r.stderr)


# --------------------------------------------------------------------------------------------
# With the CLI: train --policy, simulate --policy, animate


TRAIN = {"brockett": ["--system", "brockett"],
         "serpent": ["--system", "serpent", "--links", "5", "--controllers", "105", "--max-hits", "5000",
                     "--eval-hits", "200"],
         "scooter": ["--system", "scooter", "--max-hits", "5000"]}


def train_policy(tmp_path, system, *more):
    path = tmp_path / f"{system}.json"
    subprocess.run([CLI, "train", *TRAIN[system], *more, "--policy", str(path)], check=True, stdout=subprocess.DEVNULL)
    return path


@needs_cli
@pytest.mark.parametrize("system", ["brockett", "serpent", "scooter"])
def test_cli_policy_flies_into_a_gif(tmp_path, system):
    path = train_policy(tmp_path, system)
    policy = animate.read_policy(path)
    assert policy["system"] == system and policy["settings"]["system.name"] == system
    fly = subprocess.run([CLI, "simulate", "--policy", str(path), "--hits", "6", "--fps", "5"],
                         capture_output=True, text=True, check=True)
    frames = animate.read_frames(fly.stdout)
    assert len(animate.internal_columns(frames)) == policy["n_internal"]
    assert len(animate.external_columns(frames)) == animate.EXTERNAL_DIMENSION[system]
    np.testing.assert_allclose(frames["t"], frames["frame"] / 5.0)
    assert frames["segment"].iloc[0] == 1 and frames["boundary"].iloc[0] == 0
    assert frames["controller"].between(1, policy["k"]).all() and frames["boundary"].between(0, policy["eta"]).all()
    # The state stays on the inner side of every boundary: normals . (x_I - centre) <= offsets.
    x = frames[animate.internal_columns(frames)].to_numpy(float)
    assert ((x - policy["centre"]) @ policy["normals"].T <= policy["offsets"] + 1e-6).all()
    anim = animate.animate(policy, frames, max_frames=4, dpi=40)
    n, first, last = gif_frames(animate.save(anim, tmp_path / "a.gif"))
    assert n == min(4, len(frames)) and (first != last).any()
    if system == "serpent":  # the drawn joints are the closed form of the frame's state
        anim.draw_frame(1)
        row = frames.iloc[anim.rows[1]]
        theta = row[animate.internal_columns(frames)].to_numpy(float)
        np.testing.assert_allclose(np.column_stack(anim.artists["body"].get_data()),
                                   animate.serpent_joints(theta, row.x_E1, row.x_E2,
                                                          policy["settings"].get("system.length", 1.0)))


@needs_cli
def test_script_runs_the_cli(tmp_path):
    path = train_policy(tmp_path, "brockett", "--trials", "2")
    r = run_script(path, "-o", tmp_path / "b.gif", "--cli", CLI, "--learner", 1, "--hits", 8, "--fps", 4,
                   "--max-frames", 3, "--dpi", 30, "--write-frames", tmp_path / "f.csv")
    assert r.returncode == 0, r.stderr
    assert gif_frames(tmp_path / "b.gif")[0] == 3
    fly = subprocess.run([CLI, "simulate", "--policy", str(path), "--learner", "1", "--hits", "8", "--fps", "4"],
                         capture_output=True, text=True, check=True)
    assert (tmp_path / "f.csv").read_text() == fly.stdout
    assert animate.read_policy(path, learner=1)["seed"] != animate.read_policy(path, learner=0)["seed"]
    r = run_script(path, "-o", tmp_path / "b.gif", "--cli", CLI, "--learner", 9)
    assert r.returncode == 2 and "--learner 9" in r.stderr
