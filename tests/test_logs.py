"""The files hubowalk writes, read by other tools: Foxglove's official schemas, complete JSON
schemas, CRCs that catch damage, a ROS 2 bag that rosbags reads, a URDF three parsers agree on.
"""

from __future__ import annotations

import csv
import json
import math
import xml.etree.ElementTree as ET

import numpy as np
import pytest
from conftest import PLANS
from mcap.reader import make_reader
from readers import joint_positions, read_raw

#: hubowalk topics that carry Foxglove's well-known types
FOXGLOVE = {"/plan/pelvis": "PoseInFrame", "/plan/ankle/left": "PoseInFrame",
            "/plan/ankle/right": "PoseInFrame", "/tf": "FrameTransforms",
            "/scene": "SceneUpdate", "/terrain": "SceneUpdate", "/plan/joints": "JointStates",
            "/sim/joints": "JointStates", "/sim/command": "JointStates", "/log": "Log"}


@pytest.fixture(scope="module")
def files(tmp_path_factory, turning_mcap):
    from click.testing import CliRunner

    from hubowalk.cli import main

    d = tmp_path_factory.mktemp("logs")
    plan = d / "p.yaml"
    plan.write_text("name: short\nsteps:\n  - {stride: 0.05, repeat: 3}\n  - {}\n")
    runner = CliRunner()
    for args in (["plan", PLANS / "turning.yaml", "-o", d / "plan1k.mcap", "--rate", "1000"],
                 ["simulate", plan, "-o", d / "sim.mcap", "--bump", "x=0.3,y=1.0,height=0.01"]):
        res = runner.invoke(main, [str(a) for a in args], catch_exceptions=False)
        assert res.exit_code == 0, res.output
    return {"plan": turning_mcap, "plan1k": d / "plan1k.mcap", "sim": d / "sim.mcap",
            "dir": d}


@pytest.fixture(scope="module")
def raw_of(files):
    """``raw_of(kind)``: :func:`readers.read_raw` of ``files[kind]``, read once for the tests
    that only look at it (do not change what it returns)."""
    read: dict[str, dict] = {}

    def _raw(kind):
        if kind not in read:
            read[kind] = read_raw(files[kind])
        return read[kind]

    return _raw


def _summary(path):
    with open(path, "rb") as fh:
        return make_reader(fh).get_summary()


def test_bulk_protobuf_is_byte_for_byte_foxglove_sdks_encoding():
    from foxglove.messages import (
        FrameTransform,
        FrameTransforms,
        JointState,
        JointStates,
        Pose,
        PoseInFrame,
        Quaternion,
        Timestamp,
        Vector3,
    )

    from hubowalk.protowire import RowEncoder, frame_transforms, joint_states, pose_in_frame

    rng = np.random.default_rng(3)
    # times whose seconds and nanos need 1..5 varint bytes (all nonzero: the SDK leaves
    # zero fields out, hubowalk writes every field)
    t = np.array([1_000_000_001, 3_000_000_127, 200_000_016_384, 17_002_097_152,
                  9_268_435_456, 16_999_999_999], dtype=np.int64)
    v = rng.uniform(0.1, 2.0, (len(t), 14))
    pairs = [("world", "pelvis"), ("pelvis", "LHY_link")]
    for k, (ti, got_pose, got_tf, got_js) in enumerate(zip(
            t, RowEncoder(pose_in_frame("world")).encode(t, v[:, :7]),
            RowEncoder(frame_transforms(pairs)).encode(t, v),
            RowEncoder(joint_states(["A", "B"], 3)).encode(t, v[:, :6]))):
        ts = Timestamp(sec=int(ti // 10**9), nsec=int(ti % 10**9))
        x = v[k]
        want = PoseInFrame(timestamp=ts, frame_id="world", pose=Pose(
            position=Vector3(x=x[0], y=x[1], z=x[2]),
            orientation=Quaternion(x=x[3], y=x[4], z=x[5], w=x[6])))
        assert got_pose == want.encode()
        want = FrameTransforms(transforms=[FrameTransform(
            timestamp=ts, parent_frame_id=p, child_frame_id=c,
            translation=Vector3(x=x[7 * i], y=x[7 * i + 1], z=x[7 * i + 2]),
            rotation=Quaternion(x=x[7 * i + 3], y=x[7 * i + 4], z=x[7 * i + 5],
                                w=x[7 * i + 6])) for i, (p, c) in enumerate(pairs)])
        assert got_tf == want.encode()
        want = JointStates(timestamp=ts, joints=[
            JointState(name=n, position=x[i], velocity=x[2 + i], effort=x[4 + i])
            for i, n in enumerate("AB")])
        assert got_js == want.encode()


@pytest.mark.parametrize("kind", ["plan", "sim"])
def test_foxglove_topics_carry_the_official_schemas_and_decode_with_them(files, raw_of, kind):
    import foxglove.messages as fm

    summary = _summary(files[kind])
    raw = raw_of(kind)
    seen = set()
    for channel in summary.channels.values():
        schema = summary.schemas[channel.schema_id]
        if channel.topic in FOXGLOVE:
            name = FOXGLOVE[channel.topic]
            official = getattr(fm, name).get_schema()
            assert schema.name == f"foxglove.{name}" and schema.encoding == "protobuf"
            assert channel.message_encoding == "protobuf"
            assert schema.data == bytes(official.data), channel.topic
            seen.add(channel.topic)
        else:
            assert schema.name.startswith(("hubowalk.", "std_msgs/")), channel.topic
            assert schema.encoding == "jsonschema" and channel.message_encoding == "json"
    want = {"/plan/pelvis", "/tf", "/scene"} | (
        {"/sim/joints", "/sim/command", "/terrain", "/log"} if kind == "sim" else
        {"/plan/joints"})
    assert want <= seen
    # decoded with those descriptors (readers.read_raw): what the generator planned
    tf = raw["/tf"][len(raw["/tf"]) // 2][2]["transforms"]
    assert {t["child_frame_id"] for t in tf} >= {"pelvis", "LKN_link", "right_foot"}
    q = [[t["rotation"][k] for k in "xyzw"] for t in tf]
    np.testing.assert_allclose(np.linalg.norm(q, axis=1), 1.0, atol=1e-12)


def _check_schema(node, path, problems):
    """Foxglove's loader (both generations): every object has properties, every array
    items, every type one string."""
    t = node.get("type")
    if not isinstance(t, str):
        problems.append(f"{path}: type {t!r}")
        return
    if t == "object":
        if "properties" not in node:
            problems.append(f"{path}: object without properties")
        for k, sub in node.get("properties", {}).items():
            _check_schema(sub, f"{path}.{k}", problems)
    elif t == "array":
        if "items" not in node:
            problems.append(f"{path}: array without items")
        else:
            _check_schema(node["items"], f"{path}[]", problems)


def _conforms(msg, node, path, problems):
    t = node["type"]
    ok = {"object": isinstance(msg, dict), "string": isinstance(msg, str),
          "integer": isinstance(msg, int) and not isinstance(msg, bool),
          "number": isinstance(msg, (int, float)) and not isinstance(msg, bool),
          "boolean": isinstance(msg, bool), "array": isinstance(msg, list)}[t]
    if not ok:
        problems.append(f"{path}: {msg!r} is not {t}")
        return
    if t == "number" and not math.isfinite(msg):
        problems.append(f"{path}: {msg!r}")
    if t == "object":
        for k, v in msg.items():
            if k not in node["properties"]:
                problems.append(f"{path}.{k}: not in the schema")
            else:
                _conforms(v, node["properties"][k], f"{path}.{k}", problems)


@pytest.mark.parametrize("kind", ["plan", "sim"])
def test_own_json_schemas_are_complete_and_every_message_keeps_to_its_schema(files, raw_of,
                                                                            kind):
    summary = _summary(files[kind])
    raw = raw_of(kind)
    problems: list[str] = []
    for channel in summary.channels.values():
        schema = summary.schemas[channel.schema_id]
        if schema.encoding != "jsonschema":
            continue
        body = json.loads(schema.data)
        _check_schema(body, channel.topic, problems)
        for _, _, msg in raw[channel.topic]:
            _conforms(msg, body, channel.topic, problems)
    assert not problems, problems[:10]
    if kind == "sim":
        # the ZMP while no foot is loaded has no x, y: left out, never null
        zmp = [m for _, _, m in raw["/sim/zmp"]]
        assert all(("x" in m) == ("y" in m) for m in zmp)


def test_a_flipped_byte_is_an_error_never_data(files, run, tmp_path):
    from hubowalk.mcaplog import DamagedLogError, read_topics

    data = bytearray(files["plan"].read_bytes())
    for where in (len(data) // 3, len(data) // 2, len(data) - 200):
        bad = tmp_path / f"bad{where}.mcap"
        damaged = bytearray(data)
        damaged[where] ^= 0x10
        bad.write_bytes(bytes(damaged))
        with pytest.raises(DamagedLogError):
            read_topics(str(bad))
        res = run("export", "csv", bad, "-o", tmp_path / f"c{where}")
        assert res.exit_code == 2 and "Traceback" not in res.stderr and str(bad) in res.stderr
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(bytes(data[: len(data) // 2]))
    res = run("export", "csv", cut, "-o", tmp_path / "cc")
    assert res.exit_code == 2 and "incomplete" in res.stderr


def test_csv_numbers_are_floats_where_the_fields_are_numbers(files, run, tmp_path):
    out = tmp_path / "c"
    assert run("export", "csv", files["sim"], "-o", out).exit_code == 0
    for name in ("tf.csv", "sim.pelvis.csv", "sim.controllers.csv", "sim.joints.csv",
                 "plan.pelvis.csv"):
        with open(out / name) as fh:
            rows = list(csv.reader(fh))
        for row in rows[1:]:
            for cell in row:
                # a float's text: a point or an exponent (what pandas reads as float64)
                assert cell == "" or any(c in cell for c in ".eEn"), (name, cell)
    with open(out / "plan.steps.csv") as fh:
        header = next(csv.reader(fh))
    assert header[:11] == ["time", "index", "swing", "t1", "t2", "t0", "b", "f", "period",
                           "dsp_ratio", "sway"]


def test_ros2_export_reads_back_with_rosbags_as_standard_types(files, raw_of, run, tmp_path):
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore

    out = tmp_path / "sim.ros2.mcap"
    res = run("export", "ros2", files["sim"], "-o", out)
    assert res.exit_code == 0, res.output
    ts = get_typestore(Stores.ROS2_HUMBLE)
    src = raw_of("sim")
    with open(out, "rb") as fh:
        header_profile = make_reader(fh).get_header().profile
    assert header_profile == "ros2"
    got: dict[str, list] = {}
    with Reader(out) as reader:
        types = {c.topic: c.msgtype for c in reader.connections}
        qos = {c.topic: c.ext.offered_qos_profiles for c in reader.connections}
        for conn, t, data in reader.messages():
            got.setdefault(conn.topic, []).append((t, ts.deserialize_cdr(data, conn.msgtype)))
    assert types["/sim/joints"] == types["/sim/command"] == "sensor_msgs/msg/JointState"
    assert types["/plan/pelvis"] == "geometry_msgs/msg/PoseStamped"
    assert types["/sim/ft/left"] == "geometry_msgs/msg/WrenchStamped"
    assert types["/sim/imu"] == "sensor_msgs/msg/Imu"
    assert types["/tf"] == types["/tf_static"] == "tf2_msgs/msg/TFMessage"
    assert types["/robot_description"] == "std_msgs/msg/String"
    assert qos["/robot_description"][0].durability.name == "TRANSIENT_LOCAL"
    for topic in ("/sim/joints", "/plan/pelvis", "/sim/ft/left", "/tf", "/sim/imu"):
        assert len(got[topic]) == len(src[topic]), topic
    k = len(src["/sim/joints"]) // 2
    t_ns, js = got["/sim/joints"][k]
    want = src["/sim/joints"][k]
    assert t_ns == want[1]
    assert js.header.stamp.sec * 10**9 + js.header.stamp.nanosec == t_ns
    assert dict(zip(js.name, js.position)) == joint_positions(want[2])
    assert list(js.effort) == [j["effort"] for j in want[2]["joints"]]
    pose = got["/plan/pelvis"][k][1].pose.position
    p = src["/plan/pelvis"][k][2]["pose"]["position"]
    assert (pose.x, pose.y, pose.z) == (p["x"], p["y"], p["z"])
    robot = ET.fromstring(got["/robot_description"][0][1].data)
    fixed = {j.find("child").get("link") for j in robot.iter("joint") if j.get("type") == "fixed"}
    static = {tr.child_frame_id for tr in got["/tf_static"][0][1].transforms}
    moving = {tr.child_frame_id for tr in got["/tf"][k][1].transforms}
    assert static == fixed and fixed and not (static & moving)
    assert "LKN_link" in moving
    # a plan file: its joints too
    out = tmp_path / "plan.ros2.mcap"
    assert run("export", "ros2", files["plan"], "-o", out).exit_code == 0
    src = raw_of("plan")
    with Reader(out) as reader:
        conns = [c for c in reader.connections if c.topic == "/plan/joints"]
        assert conns and conns[0].msgtype == "sensor_msgs/msg/JointState"
        msgs = [ts.deserialize_cdr(d, c.msgtype) for c, _, d in reader.messages(conns)]
    assert len(msgs) == len(src["/plan/joints"])
    assert dict(zip(msgs[7].name, msgs[7].position)) == joint_positions(src["/plan/joints"][7][2])


def test_ros2_export_of_a_damaged_file_exits_2(files, run, tmp_path):
    data = bytearray(files["sim"].read_bytes())
    data[len(data) // 2] ^= 0xFF
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(bytes(data))
    out = tmp_path / "o.mcap"
    res = run("export", "ros2", bad, "-o", out)
    assert res.exit_code == 2 and not out.exists() and "Traceback" not in res.stderr


# ---------------------------------------------------------------------- the URDF

@pytest.fixture(scope="module")
def urdf_text():
    from hubowalk.model import RobotModel
    from hubowalk.robotviz import urdf

    return urdf(RobotModel.load())


def test_urdf_parses_the_same_in_three_parsers_with_the_models_mass(urdf_text, tmp_path):
    import mujoco
    import pinocchio as pin
    import yourdfpy
    from urdf_parser_py.urdf import URDF

    from hubowalk.model import builtin_path

    mj = mujoco.MjModel.from_xml_path(builtin_path())
    bodies = {mj.body(b).name for b in range(1, mj.nbody)}
    hinges = {mj.joint(j).name for j in range(mj.njnt)
              if mj.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE}
    mass = float(mj.body_mass[1:].sum())
    assert abs(mass - 55.0) < 0.5

    a = URDF.from_xml_string(urdf_text)
    path = tmp_path / "r.urdf"
    path.write_text(urdf_text)
    b = yourdfpy.URDF.load(str(path), load_meshes=False, build_scene_graph=True)
    c = pin.buildModelFromXML(urdf_text)
    links_a = {link.name for link in a.links}
    links_b = set(b.link_map)
    links_c = {f.name for f in c.frames if f.type == pin.FrameType.BODY}
    assert links_a == links_b == links_c == bodies
    moving_a = {j.name for j in a.joints if j.type == "revolute"}
    moving_b = {n for n, j in b.joint_map.items() if j.type == "revolute"}
    moving_c = {c.names[i] for i in range(1, c.njoints)}
    assert moving_a == moving_b == moving_c == hinges
    assert abs(sum(link.inertial.mass for link in a.links) - mass) < 1e-6
    assert abs(sum(link.inertial.mass for link in b.link_map.values()) - mass) < 1e-6
    assert abs(sum(i.mass for i in c.inertias) - mass) < 1e-6


def test_urdf_has_every_geom_limits_from_the_model_and_passive_compliance(urdf_text):
    import mujoco

    from hubowalk.model import builtin_path

    mj = mujoco.MjModel.from_xml_path(builtin_path())
    root = ET.fromstring(urdf_text)
    links = {link.get("name"): link for link in root.iter("link")}
    for b in range(1, mj.nbody):
        n = int(sum(mj.geom_bodyid == b))
        name = mj.body(b).name
        capsules = int(sum((mj.geom_bodyid == b) & (mj.geom_type == mujoco.mjtGeom.mjGEOM_CAPSULE)))
        # a capsule is a cylinder and two spheres
        want = n + 2 * capsules
        assert len(links[name].findall("visual")) == want, name
        assert len(links[name].findall("collision")) == want, name
    for name in ("RHP_link", "LKN_link", "left_arm", "RHY_link"):
        assert links[name].findall("visual"), name
    joints = {j.get("name"): j for j in root.iter("joint")}
    for a in range(mj.nu):
        j = mj.joint(int(mj.actuator_trnid[a, 0])).name
        limit = joints[j].find("limit")
        assert float(limit.get("effort")) == pytest.approx(float(mj.actuator_forcerange[a, 1]))
        kv = -float(mj.actuator_biasprm[a, 2])
        assert float(limit.get("velocity")) == pytest.approx(mj.actuator_forcerange[a, 1] / kv)
    for j in ("RAP_comp", "RAR_comp", "LAP_comp", "LAR_comp"):
        assert float(joints[j].find("limit").get("effort")) == 0.0
        assert f"{j}: passive" in urdf_text


def test_scene_draws_every_body_with_a_geom(files, raw_of):
    import mujoco

    from hubowalk.model import builtin_path

    mj = mujoco.MjModel.from_xml_path(builtin_path())
    scene = raw_of("plan")["/scene"][0][2]
    drawn = {e["frame_id"]: e for e in scene["entities"]}
    for b in range(1, mj.nbody):
        n = int(sum(mj.geom_bodyid == b))
        if not n:
            continue
        e = drawn[mj.body(b).name]
        assert len(e["cubes"]) + len(e["cylinders"]) >= 1 or len(e["spheres"]) >= n
        assert e["frame_locked"]


@pytest.mark.parametrize("kind", ["plan1k", "sim"])
def test_chunks_follow_each_other_in_time_so_a_second_opens_few(files, kind):
    with open(files[kind], "rb") as fh:
        reader = make_reader(fh, validate_crcs=True)
        chunks = sorted(reader.get_summary().chunk_indexes, key=lambda c: c.chunk_start_offset)
        times = [m.log_time for _, _, m in reader.iter_messages(log_time_order=False)]
    assert times == sorted(times)              # the file's own order, across topics
    assert all(b.message_start_time >= a.message_end_time for a, b in zip(chunks, chunks[1:]))
    if kind == "plan1k":
        assert len(chunks) > 4                 # a file of many chunks
    end = chunks[-1].message_end_time
    for start in range(0, end, 10**9):
        opened = [c for c in chunks if c.message_start_time < start + 10**9
                  and c.message_end_time >= start]
        assert len(opened) <= 2


def test_reading_a_long_file_reports_its_progress(fig5_mcap, monkeypatch):
    """export csv shows a bar from this: the reader tells how many messages it has read."""
    from hubowalk import mcaplog
    from hubowalk.mcaplog import list_topics, read_topics

    monkeypatch.setattr(mcaplog, "PROGRESS_EVERY", 100)
    seen: list[int] = []
    data = read_topics(str(fig5_mcap), None, progress=seen.append)
    total = sum(n for _, n in list_topics(str(fig5_mcap)).values())
    assert sum(len(d.t) for d in data.values()) == total
    assert seen == list(range(100, total + 1, 100)) and seen
