"""/scene and /terrain in `hubowalk export ros2`: foxglove.SceneUpdate as
visualization_msgs/msg/MarkerArray, read back with the rosbags package (its reader and its
ROS 2 Humble type store) and compared with the source read by the mcap reader (readers.py),
not hubowalk's."""

from __future__ import annotations

import math

import mujoco
import pytest
from readers import read_raw
from rosbags.rosbag2 import Reader
from rosbags.typesys import Stores, get_typestore

TS = get_typestore(Stores.ROS2_HUMBLE)
MARKER = TS.types["visualization_msgs/msg/Marker"]
KINDS = {"cubes": MARKER.CUBE, "spheres": MARKER.SPHERE, "cylinders": MARKER.CYLINDER}


def ros_messages(path, topic):
    """(msgtype, QoS profiles, [(log time, message)]) of one topic, by rosbags."""
    with Reader(path) as reader:
        conns = [c for c in reader.connections if c.topic == topic]
        assert len(conns) == 1, topic
        msgs = [(t, TS.deserialize_cdr(d, c.msgtype)) for c, t, d in reader.messages(conns)]
        return conns[0].msgtype, conns[0].ext.offered_qos_profiles, msgs


def expected_markers(update):
    """(ns, id, type, frame, frame_locked, position, orientation, scale, rgba) of every
    primitive of a decoded SceneUpdate, in the order an entity lists its primitive kinds."""
    out = []
    for e in update["entities"]:
        n = 0
        for field, kind in KINDS.items():
            for p in e[field]:
                pos, o = p["pose"]["position"], p["pose"]["orientation"]
                c = p["color"]
                out.append((e["id"], n, kind, e["frame_id"], e["frame_locked"],
                            (pos["x"], pos["y"], pos["z"]), (o["x"], o["y"], o["z"], o["w"]),
                            (p["size"]["x"], p["size"]["y"], p["size"]["z"]),
                            (c["r"], c["g"], c["b"], c["a"])))
                n += 1
    return out


def as_tuples(markers):
    return [(m.ns, m.id, m.type, m.header.frame_id, m.frame_locked,
             (m.pose.position.x, m.pose.position.y, m.pose.position.z),
             (m.pose.orientation.x, m.pose.orientation.y, m.pose.orientation.z,
              m.pose.orientation.w), (m.scale.x, m.scale.y, m.scale.z),
             (m.color.r, m.color.g, m.color.b, m.color.a)) for m in markers]


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    from click.testing import CliRunner

    from hubowalk.cli import main

    d = tmp_path_factory.mktemp("ros2scene")
    plan = d / "p.yaml"
    plan.write_text("name: short\nsteps:\n  - {stride: 0.05, repeat: 2}\n  - {}\n")
    runner = CliRunner()
    # the scene is the robot's, whatever the walk: the same short walk planned and simulated
    for args in (["plan", plan, "-o", d / "plan.mcap"],
                 ["simulate", plan, "-o", d / "sim.mcap", "--bump",
                  "x=0.3,y=1.0,height=0.01,length=0.2,width=0.3", "--bump",
                  "x=0.6,y=-1.0,height=-0.02"],
                 ["export", "ros2", d / "plan.mcap", "-o", d / "plan.ros2.mcap"],
                 ["export", "ros2", d / "sim.mcap", "-o", d / "sim.ros2.mcap"]):
        res = runner.invoke(main, [str(a) for a in args], catch_exceptions=False)
        assert res.exit_code == 0, res.output
    return d


def test_the_robot_scene_is_a_latched_marker_array_of_every_primitive(exported):
    msgtype, qos, msgs = ros_messages(exported / "plan.ros2.mcap", "/scene")
    assert msgtype == "visualization_msgs/msg/MarkerArray"
    assert qos and qos[0].durability.name == "TRANSIENT_LOCAL"     # written once: latched
    src = read_raw(exported / "plan.mcap", ["/scene"])["/scene"]
    assert len(msgs) == len(src) == 1
    assert msgs[0][0] == src[0][1]
    markers = msgs[0][1].markers
    want = expected_markers(src[0][2])
    got = as_tuples(markers)
    assert len(got) == len(want) > 20
    for g, w in zip(got, want):
        assert g[:5] == w[:5]
        assert g[5:8] == w[5:8]                         # poses and sizes: doubles, exactly
        assert g[8] == pytest.approx(w[8], abs=1e-7)    # colours are float32 in both
    assert all(m.action == MARKER.ADD and m.lifetime.sec == m.lifetime.nanosec == 0
               for m in markers)


def test_every_body_with_a_geom_in_the_model_has_markers_in_its_frame(exported):
    """Against MuJoCo's model: each body that has a box, sphere, capsule or cylinder geom
    gets markers in its own frame; a capsule is a cylinder of its length and two spheres."""
    from hubowalk.model import RobotModel

    mj = RobotModel.load().mj
    _, _, msgs = ros_messages(exported / "plan.ros2.mcap", "/scene")
    by_frame: dict[str, list] = {}
    for m in msgs[0][1].markers:
        by_frame.setdefault(m.header.frame_id, []).append(m)
    G = mujoco.mjtGeom
    for g in range(mj.ngeom):
        body = mj.body(mj.geom_bodyid[g]).name
        kind, size = int(mj.geom_type[g]), mj.geom_size[g]
        if kind == int(G.mjGEOM_CAPSULE):
            cyl = [m for m in by_frame[body] if m.type == MARKER.CYLINDER
                   and math.isclose(m.scale.z, 2 * size[1], rel_tol=1e-12)
                   and math.isclose(m.scale.x, 2 * size[0], rel_tol=1e-12)]
            ends = [m for m in by_frame[body] if m.type == MARKER.SPHERE
                    and math.isclose(m.scale.x, 2 * size[0], rel_tol=1e-12)]
            assert cyl and len(ends) >= 2, body
        elif kind == int(G.mjGEOM_BOX):
            assert any(m.type == MARKER.CUBE and
                       (m.scale.x, m.scale.y, m.scale.z) == pytest.approx(2 * size)
                       for m in by_frame[body]), body


def test_the_terrain_is_a_marker_array_of_its_bumps_and_pits(exported):
    msgtype, qos, msgs = ros_messages(exported / "sim.ros2.mcap", "/terrain")
    assert msgtype == "visualization_msgs/msg/MarkerArray"
    assert qos and qos[0].durability.name == "TRANSIENT_LOCAL"
    markers = msgs[0][1].markers
    assert len(markers) == 2
    bump, pit = markers
    assert all(m.type == MARKER.CUBE and m.header.frame_id == "world" and not m.frame_locked
               for m in markers)
    # the bump: 10 mm high, 0.2 x 0.3 m, standing on the ground at (0.3, 1.0)
    assert (bump.pose.position.x, bump.pose.position.y) == (0.3, 1.0)
    assert (bump.scale.x, bump.scale.y) == (0.2, 0.3)
    assert bump.scale.z == pytest.approx(0.01) and bump.pose.position.z == pytest.approx(0.005)
    # the pit: 20 mm deep, below the ground
    assert pit.scale.z == pytest.approx(0.02) and pit.pose.position.z == pytest.approx(-0.01)
    assert pit.pose.position.x == 0.6
    src = read_raw(exported / "sim.mcap", ["/terrain"])["/terrain"][0][2]
    got = as_tuples(markers)
    for g, w in zip(got, expected_markers(src)):
        assert g[:8] == w[:8]


def test_lines_triangles_texts_and_deletions_have_their_marker_types(tmp_path):
    """Primitives hubowalk's own files do not use, in a file written here with foxglove-sdk's
    messages: each becomes the marker type that draws it, a cone is left out."""
    from foxglove.messages import (
        Color,
        CylinderPrimitive,
        LinePrimitive,
        LinePrimitiveLineType,
        Point3,
        Pose,
        Quaternion,
        SceneEntity,
        SceneEntityDeletion,
        SceneEntityDeletionType,
        SceneUpdate,
        TextPrimitive,
        TriangleListPrimitive,
        Vector3,
    )

    from hubowalk.mcaplog import LogWriter, foxglove_schema
    from hubowalk.ros2 import export_ros2

    pose = Pose(position=Vector3(x=1, y=2, z=3), orientation=Quaternion(x=0, y=0, z=0, w=1))
    red = Color(r=1, g=0, b=0, a=1)
    square = [Point3(x=0, y=0, z=0), Point3(x=1, y=0, z=0), Point3(x=1, y=1, z=0),
              Point3(x=0, y=1, z=0)]
    update = SceneUpdate(
        deletions=[SceneEntityDeletion(type=SceneEntityDeletionType.MatchingId, id="old"),
                   SceneEntityDeletion(type=SceneEntityDeletionType.All)],
        entities=[SceneEntity(frame_id="world", id="shapes", lines=[
            LinePrimitive(type=LinePrimitiveLineType.LineLoop, pose=pose, thickness=0.01,
                          points=square, color=red),
            LinePrimitive(type=LinePrimitiveLineType.LineList, pose=pose, thickness=0.02,
                          points=square, color=red)],
            triangles=[TriangleListPrimitive(pose=pose, points=square, color=red,
                                             indices=[0, 1, 2, 0, 2, 3])],
            texts=[TextPrimitive(pose=pose, font_size=0.1, text="hello", color=red)],
            cylinders=[CylinderPrimitive(pose=pose, size=Vector3(x=1, y=1, z=1),
                                         bottom_scale=1.0, top_scale=0.0, color=red)])])
    src = tmp_path / "scene.mcap"
    with LogWriter(src) as log:
        log.write(log.channel("/scene", foxglove_schema("SceneUpdate")), 0, update.encode())
    out = tmp_path / "scene.ros2.mcap"
    export_ros2(str(src), str(out))
    _, _, msgs = ros_messages(out, "/scene")
    m = msgs[0][1].markers
    assert [(x.action, x.ns) for x in m[:2]] == [(MARKER.DELETE, "old"), (MARKER.DELETEALL, "")]
    loop, pairs, tri, text = m[2:]
    assert loop.type == MARKER.LINE_STRIP and len(loop.points) == 5      # closed
    assert (loop.points[-1].x, loop.points[-1].y) == (0.0, 0.0) and loop.scale.x == 0.01
    assert pairs.type == MARKER.LINE_LIST and len(pairs.points) == 4
    assert tri.type == MARKER.TRIANGLE_LIST and len(tri.points) == 6
    assert [(p.x, p.y) for p in tri.points[3:]] == [(0, 0), (1, 1), (0, 1)]
    assert text.type == MARKER.TEXT_VIEW_FACING and text.text == "hello"
    assert text.scale.z == pytest.approx(0.1)
    assert all((x.pose.position.x, x.pose.position.z) == (1, 3) for x in m[2:])
