"""Figures, the Foxglove layout and the video: real files, of the right size, not blank."""

import json

import numpy as np
import pytest
from conftest import PLANS, ROOT
from PIL import Image

#: on one xdist worker (with the sweep's figure, tests/test_sweep.py): matplotlib's import and
#: first figure (0.75 CPU-s) and the renderer's GL context made in one process, not in both
pytestmark = pytest.mark.xdist_group("figures")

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
    # the file formats, of a short walk (the 25-step walk drew the same figure, longer)
    for ext, magic in ((".svg", b"<?xml"), (".pdf", b"%PDF")):
        out = tmp_path / f"f{ext}"
        assert run("plot", PLANS / "fig5_crossing.yaml", "-o", out, "--kind",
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
    # 16x: three frames of the 7.4 s run (one at 0, then every 1/fps; 2.3 frame periods,
    # not a whole number, so that a count off by one either way fails): a frame costs 0.3 s
    # of software rendering, and the count, size and content are judged the same on three
    expected = frame_count((t[-1] - t[0]) / 16.0, 5.0)
    assert expected == 3
    gif = tmp_path / "walk.gif"
    res = run("render", run_file, "-o", gif, "--fps", "5", "--size", "96", "64", "--speed", "16")
    assert res.exit_code == 0, res.output
    img = Image.open(gif)
    assert img.n_frames == expected and img.size == (96, 64)
    frame = np.asarray(img.convert("RGB"), dtype=float)
    assert frame.std() > 5
    mp4 = tmp_path / "walk.mp4"
    res = run("render", run_file, "-o", mp4, "--fps", "5", "--size", "96", "64", "--speed", "16")
    assert res.exit_code == 0, res.output
    reader = imageio_ffmpeg.read_frames(str(mp4))
    meta = next(reader)
    assert tuple(meta["size"]) == (96, 64)
    assert sum(1 for _ in reader) == expected


def test_render_refuses_what_it_cannot_show(run, tmp_path, fig5_mcap):
    plan_file = fig5_mcap
    res = run("render", plan_file, "-o", tmp_path / "v.mp4")
    assert res.exit_code == 2 and "not a simulation run" in res.stderr
    res = run("render", plan_file, "-o", tmp_path / "v.avi")
    assert res.exit_code == 2


def _resolve(msg, path):
    """The value at a Foxglove message path (``a.b``, ``joints[:]{name=="LKN"}.position``)."""
    import re

    for part in re.findall(r'[^.{]+(?:\{[^}]*\})?', path):
        m = re.fullmatch(r'(\w+)\[:\]\{(\w+)=="(\w+)"\}', part)
        if m:
            msg = next(x for x in msg[m.group(1)] if x[m.group(2)] == m.group(3))
        else:
            msg = msg[part]
    return msg


def test_the_foxglove_layout_shows_fields_the_files_have(run, tmp_path, run_file, fig5_mcap):
    from readers import message_counts, read_raw

    layout = json.loads((ROOT / "layouts" / "hubowalk.json").read_text())
    plan_file = fig5_mcap
    # the topics that have messages in either file
    topics = {t for path in (plan_file, run_file) for t, n in message_counts(path).items() if n}
    cfgs = layout["configById"]

    def topic_of(value: str) -> str:
        return next(t for t in sorted(topics, key=len, reverse=True)
                    if value.startswith(t + "."))

    plotted_topics = sorted({topic_of(p["value"]) for c in cfgs.values()
                             for p in c.get("paths", [])})
    # decoded: the run's topics where both have one
    raw = read_raw(plan_file, plotted_topics) | read_raw(run_file, plotted_topics)
    three_d = [c for k, c in cfgs.items() if k.startswith("3D!")]
    assert three_d and all(three_d[0]["topics"][t]["visible"] for t in ("/scene", "/tf"))
    for cfg in cfgs.values():
        for p in cfg.get("paths", []):
            topic = topic_of(p["value"])
            field = p["value"][len(topic) + 1:]
            # every path names a number the messages have
            values = [_resolve(m, field) for _, _, m in raw[topic][1:50]]
            assert all(isinstance(v, (int, float)) for v in values), p["value"]
        for topic in cfg.get("topics", {}):
            assert topic in topics
    plotted = {k: {p["value"] for p in c.get("paths", [])} for k, c in cfgs.items()}
    # the planned against the measured ZMP, in one plot
    assert any({"/plan/zmp.y", "/sim/zmp.y"} <= v for v in plotted.values())
    # the landing holds on an axis of their own
    assert {"/sim/controllers.landing_hold"} in plotted.values()


# ---------------------------------------------------------------------- what the figures show

def _lines(fig):
    return [line for ax in fig.axes for line in ax.get_lines()]


def _has_line(fig, x, y, scale=1.0):
    """A line of the figure whose data are (x, y * scale)."""
    x, y = np.asarray(x), np.asarray(y) * scale
    for line in _lines(fig):
        xd, yd = np.asarray(line.get_xdata(), float), np.asarray(line.get_ydata(), float)
        if xd.shape == x.shape and np.allclose(xd, x, equal_nan=True) and \
                np.allclose(yd, y, equal_nan=True):
            return True
    return False


@pytest.fixture(scope="module")
def walks(run_file):
    from hubowalk.plots import load_walk

    return {"run": load_walk(str(run_file)), "plan": load_walk(str(PLANS / "marking_time.yaml")),
            "fig5": load_walk(str(PLANS / "fig5_crossing.yaml"))}


def test_profile_draws_the_ankles_and_pelvis_and_marks_each_step(walks):
    from hubowalk.plots import figure

    w = walks["fig5"]
    fig = figure(w, "profile")
    for topic in ("/plan/ankle/left", "/plan/ankle/right", "/plan/pelvis"):
        assert _has_line(fig, w.table(topic)["time"], w.table(topic)["x"]), topic
    # every step's t1 and t2 marked (a short walk: lines across the plot)
    xs = {round(float(line.get_xdata()[0]), 9) for line in _lines(fig)
          if len(line.get_xdata()) == 2 and line.get_xdata()[0] == line.get_xdata()[1]}
    for s in w.steps:
        assert round(s["t1"], 9) in xs and round(s["t2"], 9) in xs
    # a long walk: no forest of full-height lines
    run = figure(walks["run"], "profile")
    full = [line for line in _lines(run) if len(line.get_xdata()) == 2
            and line.get_xdata()[0] == line.get_xdata()[1]]
    assert len(full) <= 3 * 8


def test_marking_draws_sway_period_and_letters_every_change(walks):
    from hubowalk.plots import figure, step_changes

    w = walks["plan"]
    fig = figure(w, "marking")
    pel = w.table("/plan/pelvis")
    assert _has_line(fig, pel["time"], pel["y"], 1000)
    periods = [s["period"] * 1000 for s in w.steps]
    assert any(len(line.get_ydata()) == len(periods) and np.allclose(line.get_ydata(), periods)
               for line in _lines(fig))
    changes = step_changes(w.steps)
    # the plan changes its period and sway (Fig. 16's A, B, C)
    assert len(changes) >= 3
    letters = [t.get_text() for ax in fig.axes for t in ax.texts if len(t.get_text()) == 1]
    assert letters == [c[0] for c in changes]
    # no twin axis on top of the period (it hid the period line)
    assert len(fig.axes) == 3
    assert fig.axes[0].get_title().count("Fig. 16") == 1


def test_forward_draws_strides_ankles_and_one_A_per_landing_hold(walks):
    from hubowalk.plots import figure

    w = walks["run"]
    fig = figure(w, "forward")
    strides = [s["f"] * 1000 for s in w.steps]
    assert any(len(line.get_ydata()) == len(strides) and np.allclose(line.get_ydata(), strides)
               for line in _lines(fig))
    for side in ("left", "right"):
        tab = w.table(f"/plan/ankle/{side}")
        assert _has_line(fig, tab["time"], tab["x"])
    # one "A" per landing hold of the run itself, at its time
    starts = sorted(e["t"] for e in w.events if e["kind"] == "landing_hold_start")
    assert sorted(t.xy[0] for ax in fig.axes for t in ax.texts if t.get_text() == "A") == \
        pytest.approx(starts)
    # two landing holds (the events a pit makes): one "A" each, at their times
    import dataclasses

    holds = [{"kind": "landing_hold_start", "t": 2.5, "step": 2},
             {"kind": "landing_hold_end", "t": 2.6, "step": 2},
             {"kind": "landing_hold_start", "t": 4.1, "step": 4}]
    fig = figure(dataclasses.replace(w, events=holds), "forward")
    a = [t for ax in fig.axes for t in ax.texts if t.get_text() == "A"]
    assert sorted(t.xy[0] for t in a) == [2.5, 4.1]
    # the labels stay inside the plot, under its title
    for t in a:
        assert t.xyann == (2, 0) and t.xy[1] <= 1.0


def test_titles_say_the_figure_once():
    from hubowalk.plots import figure, load_walk

    w = load_walk(str(PLANS / "forward_walk.yaml"))
    fig = figure(w, "forward")
    text = fig.axes[0].get_title()
    assert text.count("Fig. 17") == 1 and text.count("forward walk") == 1


def test_zmp_draws_both_zmps_within_its_limits_without_warnings(walks):
    import warnings

    from hubowalk.plots import figure

    w = walks["run"]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        fig = figure(w, "zmp")
        fig.canvas.draw()
    zm = w.table("/sim/zmp")
    assert _has_line(fig, zm["x"], zm["y"])
    ax = fig.axes[0]
    lo, hi = ax.get_xlim()
    ok = np.isfinite(zm["x"])
    assert lo <= zm["x"][ok].min() and zm["x"][ok].max() <= hi
    assert len(ax.patches) >= len(w.steps)          # a sole per landing


def test_ft_draws_the_forces_scaled_to_the_walk_not_the_spike(walks):
    from hubowalk.plots import figure

    w = walks["run"]
    fig = figure(w, "ft")
    for side in ("left", "right"):
        ft = w.table(f"/sim/ft/{side}")
        assert _has_line(fig, ft["time"], ft["force.z"])
    ax = fig.axes[0]
    fz = w.table("/sim/ft/left")["force.z"]
    lo, hi = ax.get_ylim()
    # most of the samples fill the axis: its top is near the 99.5th percentile
    assert hi <= 1.5 * np.percentile(fz, 99.5) and hi >= np.percentile(fz, 99.5)


def test_joints_draws_every_leg_joint(walks):
    from hubowalk.model import LEG_JOINTS
    from hubowalk.plots import figure

    w = walks["run"]
    fig = figure(w, "joints")
    cmd = w.table("/sim/command")
    for name in LEG_JOINTS["right"] + LEG_JOINTS["left"]:
        assert _has_line(fig, cmd["time"], np.degrees(cmd[name])), name


@pytest.mark.parametrize("kind, topic", [
    ("profile", "/plan/ankle/left"), ("marking", "/plan/pelvis"),
    ("forward", "/plan/ankle/right"), ("zmp", "/sim/zmp"), ("ft", "/sim/ft/left"),
    ("joints", "/sim/command")])
def test_a_figure_without_its_data_is_an_error_not_an_empty_plot(walks, kind, topic):
    import dataclasses

    from hubowalk.plots import PlotError, figure

    w = walks["run"]
    tables = dict(w.tables)
    del tables[topic]
    if kind == "joints":
        del tables["/sim/joints"]
    with pytest.raises(PlotError):
        figure(dataclasses.replace(w, tables=tables), kind)
    if kind in ("marking", "forward"):
        with pytest.raises(PlotError):
            figure(dataclasses.replace(w, steps=[]), kind)


def test_readme_figures_come_from_the_script_with_the_readmes_commands():
    readme = (ROOT / "README.md").read_text()
    script = (ROOT / "docs" / "make_figures.sh").read_text()
    block = readme.split("Made with")[1].split("```sh")[1].split("```")[0]
    commands = [line.split("#")[0].strip() for line in block.splitlines()
                if line.strip().startswith("hubowalk")]
    assert len(commands) >= 3
    script_lines = [line.strip() for line in script.splitlines()]
    for cmd in commands:
        assert cmd in script_lines, cmd
    for image in ("docs/forward_walk.png", "docs/forward_walk_frame.png"):
        assert f"({image})" in readme and image in script
