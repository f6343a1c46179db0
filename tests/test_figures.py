"""Figures, the Foxglove layout and the video: real files, of the right size, not blank."""

import json

import numpy as np
import pytest
from PIL import Image

from conftest import PLANS, ROOT

RUN_PLAN = "steps:\n  - {stride: 0.0}\n  - {stride: 0.08, repeat: 3}\n  - {stride: 0.0}\n"


@pytest.fixture(scope="module")
def run_file(tmp_path_factory):
    from click.testing import CliRunner

    from hubowalk.cli import main

    d = tmp_path_factory.mktemp("run")
    plan = d / "p.yaml"
    plan.write_text(RUN_PLAN)
    out = d / "run.mcap"
    res = CliRunner().invoke(main, ["simulate", str(plan), "-o", str(out), "--bump",
                                    "x=0.32,height=-0.01,width=0.2,y=-0.09"])
    assert res.exit_code == 0, res.output
    return out


def assert_real_image(path, size):
    img = np.asarray(Image.open(path).convert("RGB"), dtype=float)
    assert img.shape[1::-1] == size
    assert img.std() > 10            # not blank: lines and text on a white background
    assert (img < 128).mean() > 0.005


@pytest.mark.parametrize("kind", ["profile", "marking", "forward", "joints"])
def test_plan_figures(run, tmp_path, kind):
    out = tmp_path / f"{kind}.png"
    res = run("plot", PLANS / "fig5_crossing.yaml", "-o", out, "--kind", kind, "--size", "8",
              "5", "--dpi", "50")
    assert res.exit_code == 0, res.output
    assert_real_image(out, (400, 250))


@pytest.mark.parametrize("kind", ["profile", "marking", "forward", "zmp", "ft", "joints"])
def test_run_figures(run, tmp_path, run_file, kind):
    out = tmp_path / f"{kind}.png"
    res = run("plot", run_file, "-o", out, "--kind", kind, "--size", "10", "6", "--dpi", "40")
    assert res.exit_code == 0, res.output
    assert_real_image(out, (400, 240))


def test_svg_and_pdf(run, tmp_path):
    for ext, magic in ((".svg", b"<?xml"), (".pdf", b"%PDF")):
        out = tmp_path / f"f{ext}"
        assert run("plot", PLANS / "forward_walk.yaml", "-o", out, "--kind",
                   "forward").exit_code == 0
        assert out.read_bytes().startswith(magic)


def test_bad_plot_input_exits_2(run, tmp_path):
    res = run("plot", PLANS / "fig5_crossing.yaml", "-o", tmp_path / "z.png", "--kind", "zmp")
    assert res.exit_code == 2 and "simulation run" in res.stderr
    assert not (tmp_path / "z.png").exists()
    assert run("plot", tmp_path / "none.mcap", "-o", tmp_path / "a.png").exit_code == 2
    res = run("plot", PLANS / "fig5_crossing.yaml", "-o", tmp_path / "a.jpg")
    assert res.exit_code == 2 and ".png" in res.stderr
    assert run("plot", PLANS / "fig5_crossing.yaml", "-o", tmp_path / "a.png", "--kind",
               "nope").exit_code == 2


def test_video_has_the_expected_frames(run, tmp_path, run_file):
    import imageio_ffmpeg

    from hubowalk.mcaplog import read_topics
    from hubowalk.render import frame_count

    t = read_topics(str(run_file), ["/sim/pelvis"])["/sim/pelvis"].t
    expected = frame_count((t[-1] - t[0]) / 8.0, 5.0)
    gif = tmp_path / "walk.gif"
    res = run("render", run_file, "-o", gif, "--fps", "5", "--size", "96", "64", "--speed", "8")
    assert res.exit_code == 0, res.output
    img = Image.open(gif)
    assert img.n_frames == expected and img.size == (96, 64)
    frame = np.asarray(img.convert("RGB"), dtype=float)
    assert frame.std() > 5
    mp4 = tmp_path / "walk.mp4"
    res = run("render", run_file, "-o", mp4, "--fps", "5", "--size", "96", "64", "--speed", "8")
    assert res.exit_code == 0, res.output
    reader = imageio_ffmpeg.read_frames(str(mp4))
    meta = next(reader)
    assert tuple(meta["size"]) == (96, 64)
    assert sum(1 for _ in reader) == expected


def test_render_refuses_what_it_cannot_show(run, tmp_path):
    plan_file = tmp_path / "p.mcap"
    run("plan", PLANS / "fig5_crossing.yaml", "-o", plan_file)
    res = run("render", plan_file, "-o", tmp_path / "v.mp4")
    assert res.exit_code == 2 and "not a simulation run" in res.stderr
    res = run("render", plan_file, "-o", tmp_path / "v.avi")
    assert res.exit_code == 2


def test_the_foxglove_layout_shows_topics_the_files_have(run, tmp_path, run_file):
    from hubowalk.mcaplog import list_topics

    layout = json.loads((ROOT / "layouts" / "hubowalk.json").read_text())
    plan_file = tmp_path / "p.mcap"
    run("plan", PLANS / "fig5_crossing.yaml", "-o", plan_file)
    topics = set(list_topics(str(run_file))) | set(list_topics(str(plan_file)))
    assert any(k.startswith("3D!") for k in layout["configById"])
    for key, cfg in layout["configById"].items():
        for p in cfg.get("paths", []):
            topic = next(t for t in sorted(topics, key=len, reverse=True)
                         if p["value"].startswith(t + "."))
            assert topic in topics
        for topic in cfg.get("topics", {}):
            assert topic in topics
