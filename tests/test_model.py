"""The built-in KHR-3 model: both MuJoCo and Pinocchio load it, and its numbers are the
documented ones (models/README.md)."""

import json
import math
import re
import shutil

import mujoco
import numpy as np
import pinocchio as pin
import pytest
from conftest import PLANS, ROOT

from hubowalk.model import LEG_JOINTS, ModelError, RobotModel, builtin_path, builtin_scene


@pytest.fixture(scope="module")
def model():
    return RobotModel.load()


def test_mujoco_and_pinocchio_load_the_same_robot(model):
    pm = pin.buildModelFromMJCF(builtin_path())
    assert pm.nq == model.mj.nq and pm.nv == model.mj.nv
    assert sum(pm.inertias[i].mass for i in range(pm.njoints)) == pytest.approx(55.0)
    assert model.mass == pytest.approx(55.0)
    names = {pm.names[i] for i in range(pm.njoints)}
    assert set(LEG_JOINTS["left"]) | set(LEG_JOINTS["right"]) <= names


def test_the_scene_adds_a_floor_and_keeps_the_robot(model):
    scene = mujoco.MjModel.from_xml_path(builtin_scene())
    assert scene.nq == model.mj.nq and scene.nu == 12
    assert mujoco.mj_name2id(scene, mujoco.mjtObj.mjOBJ_GEOM, "floor") >= 0


def test_leg_numbers_are_khr3s(model):
    for side, sign in (("left", 1), ("right", -1)):
        leg = model.legs[side]
        assert leg.hip == pytest.approx((0.0, sign * 0.0885, 0.0))
        assert (leg.thigh, leg.shank) == (pytest.approx(0.3), pytest.approx(0.3))
        assert leg.sole == pytest.approx(0.083)
        assert math.degrees(leg.upper[3]) == pytest.approx(149, abs=0.1)   # knee
    poly = model.sole_polygon("left")
    assert poly[:, 0].min() == pytest.approx(-0.081) and poly[:, 0].max() == pytest.approx(0.153)
    assert np.ptp(poly[:, 1]) == pytest.approx(0.14)


def test_height_is_125_m_standing_straight(model):
    d = mujoco.MjData(model.mj)
    d.qpos[2] = 0.6 + 0.083
    mujoco.mj_kinematics(model.mj, d)
    top = max(d.geom_xpos[g][2] + model.mj.geom_rbound[g] for g in range(model.mj.ngeom)
              if model.mj.geom_type[g] == mujoco.mjtGeom.mjGEOM_SPHERE)
    assert top == pytest.approx(1.25, abs=0.03)


def test_sensors_servos_and_ankle_compliance_are_there(model):
    mj = model.mj
    for name in ("left_ft_force", "left_ft_torque", "right_ft_force", "right_ft_torque",
                 "imu_gyro", "imu_accel"):
        assert mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_SENSOR, name) >= 0
    assert [mj.actuator(i).name for i in range(mj.nu)] == list(LEG_JOINTS["right"]) + \
        list(LEG_JOINTS["left"])
    for name in ("LAR_comp", "LAP_comp", "RAR_comp", "RAP_comp"):
        j = mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_JOINT, name)
        assert 900 <= mj.jnt_stiffness[j] <= 1500


def test_a_model_without_the_leg_joints_is_refused(tmp_path):
    bad = tmp_path / "bad.xml"
    bad.write_text('<mujoco><worldbody><body name="pelvis"><freejoint/>'
                   '<geom size="0.1"/></body></worldbody></mujoco>')
    with pytest.raises(ModelError, match="no joint named"):
        RobotModel.load(str(bad))
    with pytest.raises(ModelError, match="no such model"):
        RobotModel.load(str(tmp_path / "none.xml"))
    junk = tmp_path / "junk.xml"
    junk.write_text("<mujoco><worldbody>")
    with pytest.raises(ModelError, match="cannot load"):
        RobotModel.load(str(junk))


# ---------------------------------------------------------------------- user models

def _zmp(path):
    from mcap.reader import make_reader

    out = []
    with open(path, "rb") as fh:
        for _, _, message in make_reader(fh).iter_messages(topics=["/plan/zmp"]):
            out.append(json.loads(message.data))
    return out


def test_a_model_with_an_include_plans_the_same_zmp_as_the_robot_it_includes(run, tmp_path,
                                                                          monkeypatch):
    """Pinocchio cannot parse <include>; hubowalk gives it MuJoCo's flattened model, so the
    whole-body ZMP of models/scene.xml (which includes khr3.xml) is the built-in robot's, and
    an include relative to a model in another folder, run from elsewhere, works too."""
    plan = PLANS / "fig5_crossing.yaml"
    res = run("plan", plan, "-o", tmp_path / "builtin.mcap")
    assert res.exit_code == 0, res.output
    res = run("plan", plan, "-o", tmp_path / "scene.mcap", "--model", ROOT / "models" / "scene.xml")
    assert res.exit_code == 0, res.output
    parts = tmp_path / "robot" / "parts"
    parts.mkdir(parents=True)
    shutil.copy(builtin_path(), parts / "khr3.xml")
    main = tmp_path / "robot" / "main.xml"
    main.write_text('<mujoco model="wrapped"><include file="parts/khr3.xml"/></mujoco>')
    monkeypatch.chdir(tmp_path)
    res = run("plan", plan, "-o", tmp_path / "wrapped.mcap", "--model", main)
    assert res.exit_code == 0, res.output
    want = _zmp(tmp_path / "builtin.mcap")
    assert len(want) > 100
    for name in ("scene.mcap", "wrapped.mcap"):
        assert _zmp(tmp_path / name) == want


def test_a_robot_file_without_a_floor_walks_on_the_built_in_floor(run, tmp_path):
    robot = tmp_path / "myrobot.xml"
    shutil.copy(builtin_path(), robot)
    plan = tmp_path / "p.yaml"
    plan.write_text("steps:\n  - {stride: 0.1, repeat: 2}\n  - {stride: 0.0}\n")
    res = run("simulate", plan, "-o", tmp_path / "run.mcap", "--model", robot, "--settle", "0")
    assert res.exit_code == 0, res.output
    from mcap.reader import make_reader

    with open(tmp_path / "run.mcap", "rb") as fh:
        z = [json.loads(m.data)["z"] for _, _, m in
             make_reader(fh).iter_messages(topics=["/sim/pelvis"])]
    assert len(z) > 100 and min(z) > 0.5          # standing on a floor, not falling through


@pytest.mark.parametrize("edit, named", [
    (lambda t: re.sub(r"<actuator>.*?</actuator>", "", t, flags=re.S), "actuators on RHY"),
    (lambda t: re.sub(r'<position [^>]*joint="LKN"[^>]*/>', "", t), "actuators on LKN"),
    (lambda t: re.sub(r'<site name="left_ft"[^>]*/>', "", t), "left_ft"),
    (lambda t: re.sub(r"<sensor>.*?</sensor>", "", t, flags=re.S), "imu_gyro"),
])
def test_a_model_missing_what_the_simulation_needs_is_refused_naming_it(run, tmp_path, edit,
                                                                      named):
    robot = tmp_path / "robot.xml"
    text = open(builtin_path(), encoding="utf-8").read()
    changed = edit(text)
    assert changed != text
    robot.write_text(changed)
    plan = tmp_path / "p.yaml"
    plan.write_text("steps:\n  - {stride: 0.0}\n")
    res = run("simulate", plan, "-o", tmp_path / "run.mcap", "--model", robot)
    assert res.exit_code == 2 and named in res.output and "robot.xml" in res.output, res.output
    assert not (tmp_path / "run.mcap").exists()


CUBE_OBJ = "".join(f"v {x} {y} {z}\n" for z in (-0.05, 0.05) for x, y in
                   ((-0.05, -0.05), (0.05, -0.05), (0.05, 0.05), (-0.05, 0.05))) + \
    "f 1 3 2\nf 1 4 3\nf 5 6 7\nf 5 7 8\nf 1 2 6\nf 1 6 5\nf 2 3 7\nf 2 7 6\nf 3 4 8\n" \
    "f 3 8 7\nf 4 1 5\nf 4 5 8\n"


def test_a_mesh_relative_to_the_model_gives_pinocchio_mujocos_masses(tmp_path, monkeypatch):
    """A 2 kg box of mesh, whose inertia MuJoCo computes from the mesh file next to the
    model: run from another folder, Pinocchio's robot has MuJoCo's mass and centre of mass."""
    from hubowalk.zmp import PinocchioModel

    (tmp_path / "robot" / "meshes").mkdir(parents=True)
    (tmp_path / "robot" / "meshes" / "cube.obj").write_text(CUBE_OBJ)
    text = open(builtin_path(), encoding="utf-8").read()
    text = text.replace("<worldbody>", '<asset><mesh name="cube" file="meshes/cube.obj"/>'
                        "</asset><worldbody>", 1)
    text = text.replace('<site name="imu" pos="0 0 0.15"/>', '<site name="imu" pos="0 0 0.15"/>'
                        '<body name="pack" pos="-0.2 0 0.2"><geom type="mesh" mesh="cube" '
                        'mass="2"/></body>', 1)
    (tmp_path / "robot" / "robot.xml").write_text(text)
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    model = RobotModel.load(str(tmp_path / "robot" / "robot.xml"))
    assert model.mass == pytest.approx(57.0)
    pm = PinocchioModel(model)
    assert pm.mass == pytest.approx(model.mass, abs=1e-9)
    d = mujoco.MjData(model.mj)
    mujoco.mj_forward(model.mj, d)
    com = pin.centerOfMass(pm.model, pm.model.createData(), pm.q(d.qpos[None])[0])
    np.testing.assert_allclose(com, d.subtree_com[1], atol=1e-9)


def test_a_model_with_a_frame_gives_pinocchio_the_whole_robot(tmp_path):
    """<frame> (MuJoCo 3) around the torso: Pinocchio's MJCF parser, read directly, leaves
    the frame's bodies out (29.5 of 55 kg); given MuJoCo's compiled model it has them all,
    and the centre of mass MuJoCo computes at a bent pose."""
    from hubowalk.zmp import PinocchioModel

    text = open(builtin_path(), encoding="utf-8").read()
    text = text.replace('<body name="torso" pos="0 0 0.09">',
                        '<frame pos="0 0 0.01"><body name="torso" pos="0 0 0.08">', 1)
    at = text.index('<body name="RHY_link"')
    robot = tmp_path / "framed.xml"
    robot.write_text(text[:at] + "</frame>\n" + text[at:])
    model = RobotModel.load(str(robot))
    pm = PinocchioModel(model)
    assert model.mass == pytest.approx(55.0) and pm.mass == pytest.approx(55.0, abs=1e-9)
    d = mujoco.MjData(model.mj)
    d.qpos[:] = model.mj.qpos0
    d.qpos[7:] = np.random.default_rng(0).uniform(-0.3, 0.3, model.mj.nq - 7)
    mujoco.mj_forward(model.mj, d)
    com = pin.centerOfMass(pm.model, pm.model.createData(), pm.q(d.qpos[None])[0])
    np.testing.assert_allclose(com, d.subtree_com[1], atol=1e-12)
