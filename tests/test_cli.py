"""The command line, judged from outside: exit codes, files read back with other readers."""

import csv
import json
import math

import numpy as np
import pytest
from conftest import PLANS, SHIPPED_PLANS
from mcap.reader import make_reader
from mcap.writer import Writer

from hubowalk.gait import generate
from hubowalk.plan import load_plan

POSE_TOPICS = ("/plan/pelvis", "/plan/ankle/left", "/plan/ankle/right")


from readers import joint_positions, read_raw  # noqa: E402  (the mcap and protobuf readers)


def test_plan_writes_foxglove_poses_that_match_the_generator(planned):
    res, out = planned("forward_walk.yaml")
    assert "steps" in res.stdout and "mean speed" in res.stdout
    raw = read_raw(out)
    assert set(POSE_TOPICS) | {"/plan/steps"} <= set(raw)
    traj = generate(load_plan(PLANS / "forward_walk.yaml"))
    for topic, base in zip(POSE_TOPICS, (0, 4, 8)):
        msgs = raw[topic]
        assert all(s == "foxglove.PoseInFrame" for s, _, _ in msgs)
        assert len(msgs) == len(traj.t)
        t = np.array([lt for _, lt, _ in msgs]) / 1e9
        np.testing.assert_allclose(t, traj.t, atol=1e-9)
        xyz = np.array([[m["pose"]["position"][k] for k in "xyz"] for _, _, m in msgs])
        np.testing.assert_allclose(xyz, traj.pos[:, base:base + 3], atol=1e-12)
        q = np.array([[m["pose"]["orientation"][k] for k in "xyzw"] for _, _, m in msgs])
        np.testing.assert_allclose(np.linalg.norm(q, axis=1), 1.0, atol=1e-12)
        stamp = msgs[5][2]["timestamp"]
        assert stamp["sec"] * 10**9 + stamp["nsec"] == msgs[5][1]
    steps = raw["/plan/steps"]
    assert len(steps) == len(traj.steps) == 25


def test_plan_rate_option_sets_the_sample_rate(run, tmp_path):
    out = tmp_path / "w.mcap"
    assert run("plan", PLANS / "fig5_crossing.yaml", "-o", out, "--rate", "250").exit_code == 0
    msgs = read_raw(out)["/plan/pelvis"]
    dt = np.diff([lt for _, lt, _ in msgs])
    assert np.all(dt == 4_000_000)


@pytest.mark.parametrize("text", ["steps:\n  - {strid: 0.1}\n", "steps: [", "nothing: 1\n"])
def test_bad_plan_exits_2_without_traceback_and_writes_nothing(run, tmp_path, text):
    plan = tmp_path / "bad.yaml"
    plan.write_text(text)
    out = tmp_path / "out.mcap"
    res = run("plan", plan, "-o", out)
    assert res.exit_code == 2
    assert "bad.yaml" in res.stderr and "Traceback" not in res.stderr
    assert not out.exists() and list(tmp_path.iterdir()) == [plan]


def test_bad_plan_leaves_an_existing_output_untouched(run, tmp_path):
    out = tmp_path / "out.mcap"
    out.write_bytes(b"precious")
    plan = tmp_path / "bad.yaml"
    plan.write_text("steps:\n  - {period: 9}\n")
    res = run("plan", plan, "-o", out)
    assert res.exit_code == 2 and "bad.yaml:2" in res.stderr and "period" in res.stderr
    assert out.read_bytes() == b"precious"


def test_missing_plan_and_bad_rate_exit_2(run, tmp_path):
    assert run("plan", tmp_path / "none.yaml", "-o", tmp_path / "o.mcap").exit_code == 2
    assert run("plan", PLANS / "fig5_crossing.yaml", "-o", tmp_path / "o.mcap",
               "--rate", "0").exit_code == 2
    assert run("plan", PLANS / "fig5_crossing.yaml", "-o",
               tmp_path / "no" / "dir" / "o.mcap").exit_code == 2


def test_export_csv_writes_the_interface_columns(run, tmp_path, turning_mcap):
    out = turning_mcap
    res = run("export", "csv", out, "-o", tmp_path / "csv")
    assert res.exit_code == 0, res.output
    names = sorted(p.name for p in (tmp_path / "csv").iterdir())
    assert {"plan.pelvis.csv", "plan.ankle.left.csv", "plan.ankle.right.csv",
            "plan.steps.csv"} <= set(names)
    with open(tmp_path / "csv" / "plan.pelvis.csv") as fh:
        rows = list(csv.reader(fh))
    assert rows[0] == ["time", "x", "y", "z", "yaw"]
    yaw = np.array([float(r[4]) for r in rows[1:]])
    # twelve 15-degree turns: the yaw passes 90 degrees and stays continuous
    assert yaw[-1] == pytest.approx(math.radians(180), abs=1e-9)
    assert np.max(np.abs(np.diff(yaw))) < 0.05
    with open(tmp_path / "csv" / "plan.steps.csv") as fh:
        header = next(csv.reader(fh))
    assert header[:11] == ["time", "index", "swing", "t1", "t2", "t0", "b", "f", "period",
                           "dsp_ratio", "sway"]


def test_export_csv_topic_filter_and_unknown_topic(run, tmp_path, fig5_mcap):
    out = fig5_mcap
    res = run("export", "csv", out, "-o", tmp_path / "c", "--topic", "/plan/steps")
    assert res.exit_code == 0
    assert [p.name for p in (tmp_path / "c").iterdir()] == ["plan.steps.csv"]
    with open(tmp_path / "c" / "plan.steps.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert rows[1]["t0"] != "" and rows[0]["t0"] == ""       # no crossing in the first step
    assert float(rows[1]["b"]) == pytest.approx(0.1) and float(rows[1]["f"]) == 0.4
    res = run("export", "csv", out, "-o", tmp_path / "c", "--topic", "/nope")
    assert res.exit_code == 2 and "/nope" in res.stderr
    assert run("export", "csv", tmp_path / "missing.mcap", "-o", tmp_path).exit_code == 2
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"not an mcap file at all")
    res = run("export", "csv", junk, "-o", tmp_path / "j")
    assert res.exit_code == 2 and "Traceback" not in res.stderr


@pytest.mark.parametrize("path", SHIPPED_PLANS, ids=lambda p: p.name)
def test_check_continuity_passes_every_shipped_plan_and_its_file(run, planned, path):
    res = run("check", "continuity", path)
    assert res.exit_code == 0, res.output
    _, out = planned(path.name)           # `hubowalk plan PLAN -o FILE`, once per session
    res = run("check", "continuity", out)
    assert res.exit_code == 0, res.output


def _write_poses(path, t, x):
    """An MCAP with one PoseInFrame topic, written with the mcap writer alone."""
    with open(path, "wb") as fh:
        w = Writer(fh)
        w.start()
        sid = w.register_schema("foxglove.PoseInFrame", "jsonschema", b"{}")
        cid = w.register_channel("/plan/pelvis", "json", sid)
        for ti, xi in zip(t, x):
            ns = int(round(ti * 1e9))
            msg = {"timestamp": {"sec": ns // 10**9, "nsec": ns % 10**9}, "frame_id": "world",
                   "pose": {"position": {"x": xi, "y": 0.0, "z": 0.6},
                            "orientation": {"x": 0, "y": 0, "z": 0, "w": 1}}}
            w.add_message(cid, ns, json.dumps(msg).encode(), ns)
        w.finish()


@pytest.mark.parametrize("rate", [100.0, 1000.0])
def test_check_continuity_catches_a_planted_jump_and_a_kink(run, tmp_path, rate):
    t = np.arange(0, 4.0, 1 / rate)
    smooth = 0.1 * np.sin(2 * t) + 0.05 * t
    path = tmp_path / "ok.mcap"
    _write_poses(path, t, smooth)
    assert run("check", "continuity", path).exit_code == 0
    jump = smooth + np.where(t > 2.003, 0.005, 0.0)            # 5 mm step
    _write_poses(path, t, jump)
    res = run("check", "continuity", path)
    assert res.exit_code == 1 and "/plan/pelvis.x" in res.stderr and "position" in res.stderr
    kink = smooth + np.where(t > 1.5, 0.3 * (t - 1.5), 0.0)     # +0.3 m/s at t = 1.5 s
    _write_poses(path, t, kink)
    res = run("check", "continuity", path)
    assert res.exit_code == 1 and "velocity jump" in res.stderr
    assert "1.50" in res.stderr


def test_check_continuity_bad_input_exits_2(run, tmp_path):
    assert run("check", "continuity", tmp_path / "none.yaml").exit_code == 2
    bad = tmp_path / "bad.yaml"
    bad.write_text("steps:\n  - {stride: 9}\n")
    res = run("check", "continuity", bad)
    assert res.exit_code == 2 and "bad.yaml:2" in res.stderr


def test_plan_joints_put_through_pinocchio_land_the_ankles_of_the_file(turning_mcap):
    import pinocchio as pin

    from hubowalk.model import builtin_path

    raw = read_raw(turning_mcap, ["/plan/joints", "/plan/pelvis", "/plan/ankle/left",
                                  "/plan/ankle/right"])
    assert all(s == "foxglove.JointStates" for s, _, _ in raw["/plan/joints"])
    joints = [joint_positions(m) for _, _, m in raw["/plan/joints"]]
    assert {"RHY", "RHR", "RHP", "RKN", "RAP", "RAR", "LHY", "LHR", "LHP", "LKN", "LAP",
            "LAR"} <= set(joints[0])
    model = pin.buildModelFromMJCF(builtin_path())
    data = model.createData()
    worst = 0.0
    for k in range(0, len(joints), 7):
        pose = raw["/plan/pelvis"][k][2]["pose"]
        q = pin.neutral(model)
        q[:3] = [pose["position"][a] for a in "xyz"]
        q[3:7] = [pose["orientation"][a] for a in "xyzw"]
        for name, value in joints[k].items():
            q[model.joints[model.getJointId(name)].idx_q] = value
        pin.forwardKinematics(model, data, q)
        for side, topic in (("L", "/plan/ankle/left"), ("R", "/plan/ankle/right")):
            want = raw[topic][k][2]["pose"]["position"]
            got = data.oMi[model.getJointId(side + "AR")].translation
            worst = max(worst, max(abs(got[i] - want[a]) for i, a in enumerate("xyz")))
    assert worst < 1e-9


def test_plan_carries_the_robot_for_foxglove(run, tmp_path, fig5_mcap):
    import xml.etree.ElementTree as ET

    out = fig5_mcap
    raw = read_raw(out, ["/tf", "/plan/pelvis", "/robot_description", "/scene"])
    tf = raw["/tf"]
    assert len(tf) == len(raw["/plan/pelvis"])
    frames = {t["child_frame_id"]: t["parent_frame_id"] for t in tf[0][2]["transforms"]}
    assert frames["pelvis"] == "world" and frames["LKN_link"] == "LHP_link"
    robot = ET.fromstring(raw["/robot_description"][0][2]["data"])
    assert {j.get("name") for j in robot.iter("joint")} >= {"LKN", "RAR"}
    scene = raw["/scene"][0][2]
    assert any(e["frame_id"] == "left_foot" and e["cubes"] for e in scene["entities"])
    # the pelvis frame of /tf is the pelvis of /plan/pelvis
    for k in (0, len(tf) // 2, len(tf) - 1):
        pel = next(t for t in tf[k][2]["transforms"] if t["child_frame_id"] == "pelvis")
        pos = raw["/plan/pelvis"][k][2]["pose"]["position"]
        assert all(abs(pel["translation"][a] - pos[a]) < 1e-12 for a in "xyz")


def test_plan_summary_reports_zmp_margins_and_exports_joints(run, planned, tmp_path):
    res, out = planned("marking_time.yaml")
    assert res.exit_code == 0 and "ZMP margin" in res.stdout and "step 12" in res.stdout
    # the two topics judged here (every topic's export: test_export_csv_*, test_logs)
    res = run("export", "csv", out, "-o", tmp_path / "c", "--topic", "/plan/joints", "--topic",
              "/plan/zmp")
    assert res.exit_code == 0, res.output
    with open(tmp_path / "c" / "plan.joints.csv") as fh:
        header = next(csv.reader(fh))
    assert header[0] == "time" and header[1:7] == ["RHY", "RHR", "RHP", "RKN", "RAP", "RAR"]
    with open(tmp_path / "c" / "plan.zmp.csv") as fh:
        assert next(csv.reader(fh))[:3] == ["time", "x", "y"]


def test_unreachable_plan_is_refused_naming_the_step_time_and_amount(run, tmp_path):
    plan = tmp_path / "far.yaml"
    plan.write_text("height: 0.67\nsteps:\n  - {stride: 0.1}\n  - {stride: 0.4}\n  - {}\n")
    out = tmp_path / "far.mcap"
    res = run("plan", plan, "-o", out)
    assert res.exit_code == 2 and not out.exists()
    assert "far.yaml" in res.stderr and "step 1" in res.stderr and "mm beyond" in res.stderr
    assert "t = " in res.stderr and "Traceback" not in res.stderr


def test_plan_with_a_bad_model_exits_2(run, tmp_path):
    res = run("plan", PLANS / "fig5_crossing.yaml", "-o", tmp_path / "o.mcap", "--model",
              tmp_path / "none.xml")
    assert res.exit_code == 2 and "none.xml" in res.stderr


def test_written_mcap_is_indexed_ordered_and_streamable(turning_mcap):
    import io
    import struct
    import zlib

    from mcap.stream_reader import StreamReader

    out = turning_mcap
    with open(out, "rb") as fh:
        reader = make_reader(fh, validate_crcs=True)
        summary = reader.get_summary()
        # the order of the file itself (no sorting by the reader): log time across topics
        times = [m.log_time for _, _, m in reader.iter_messages(log_time_order=False)]
        counts = summary.statistics.channel_message_counts
        assert sum(counts.values()) == len(times) == summary.statistics.message_count
        assert times == sorted(times)
        chunks = sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset)
        assert len(chunks) > 1 and all(c.compression == "zstd" for c in chunks)
        # consecutive stretches of time: a chunk starts where the one before it ended
        assert all(b.message_start_time >= a.message_end_time for a, b in zip(chunks, chunks[1:]))
        pelvis = [m for _, _, m in reader.iter_messages(topics=["/plan/pelvis"],
                                                        starting_at=2_000_000_000,
                                                        ending_before=3_000_000_000)]
        assert len(pelvis) == 100
        meta = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
    assert meta["hubowalk"]["model"] == "khr3" and "/" not in "".join(meta["hubowalk"].values())
    data = out.read_bytes()
    # CRCs set and right: the summary's (footer) and the data section's (data end record)
    summary_start, _, summary_crc = struct.unpack("<QQI", data[-8 - 20:-8])
    assert summary_crc != 0 and zlib.crc32(data[summary_start:-12]) == summary_crc
    assert data[summary_start - 13] == 0x0F
    data_crc = struct.unpack("<I", data[summary_start - 4:summary_start])[0]
    assert data_crc != 0 and zlib.crc32(data[:summary_start - 13]) == data_crc
    # a reader that cannot seek reads the same messages, checking every chunk's CRC
    records = list(StreamReader(io.BytesIO(data), skip_magic=False,
                                validate_crcs=True).records)
    n = sum(1 for r in records if type(r).__name__ == "Message")
    assert n == len(times)
    assert all(r.uncompressed_crc != 0 for r in records if type(r).__name__ == "Chunk")


def test_numbers_that_are_not_finite_stay_out_of_json_and_nan_in_protobuf(tmp_path):
    from hubowalk.mcaplog import LogWriter, write_poses, write_rows

    out = tmp_path / "nan.mcap"
    t = np.array([0.0, 0.01])
    with LogWriter(out) as log:
        write_poses(log, "/p", t, np.array([[0.0, 1.0, 2.0], [np.nan, 1.0, 2.0]]),
                    np.zeros(2))
        write_rows(log, "/r", "hubowalk.R", t, {"a": np.array([1.0, np.inf]),
                                                "b": np.array([2.0, 3.0])}, "r")
    raw = read_raw(out)
    assert math.isnan(raw["/p"][1][2]["pose"]["position"]["x"])
    # JSON has no NaN, and the schema says number: the field is left out, never null
    assert raw["/r"][0][2]["a"] == 1.0 and "a" not in raw["/r"][1][2]
    assert raw["/r"][1][2]["b"] == 3.0
