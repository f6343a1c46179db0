"""One gather of scattered MjData values reads what the arrays hold, as they change: against
MuJoCo's own arrays indexed directly, after each of a run of physics steps (the positions,
the sensors and the frames move), and after a second MjData of the same model is made (each
gather reads its own data). A gather of a wrong index or of an array that is not float64 is
refused with a clear error."""

import mujoco
import numpy as np
import pytest

from hubowalk.mjgather import Gather, GatherError
from hubowalk.model import RobotModel, builtin_scene

MODEL = RobotModel.load()


def _spec(m, rng) -> list[tuple[str, int]]:
    """Random elements of six arrays at very different places of MjData's buffer."""
    spec = []
    for name, size in (("qpos", m.nq), ("qvel", m.nv), ("sensordata", m.nsensordata),
                       ("xpos", 3 * m.nbody), ("xaxis", 3 * m.njnt),
                       ("subtree_com", 3 * m.nbody), ("site_xmat", 9 * m.nsite)):
        spec += [(name, int(i)) for i in rng.integers(0, size, 5)]
    rng.shuffle(spec)
    return spec


def test_gather_reads_the_arrays_as_they_change():
    m = mujoco.MjModel.from_xml_path(builtin_scene())
    d = mujoco.MjData(m)
    rng = np.random.default_rng(0)
    spec = _spec(m, rng)
    g = Gather(d, spec)
    d.qpos[7:] = rng.normal(scale=0.2, size=m.nq - 7)
    d.ctrl[:] = rng.normal(scale=0.2, size=m.nu)
    for _ in range(30):
        mujoco.mj_step(m, d, 3)
        want = [float(getattr(d, n).ravel()[i]) for n, i in spec]
        assert g.values() == want
        assert g.take().tolist() == want
    assert len(set(g.values())) > 10          # the elements are not all one value
    # a second MjData: its own gather reads its own state, the first one's still the first's
    d2 = mujoco.MjData(m)
    mujoco.mj_forward(m, d2)
    g2 = Gather(d2, spec)
    assert g2.values() == [float(getattr(d2, n).ravel()[i]) for n, i in spec]
    assert g.values() == [float(getattr(d, n).ravel()[i]) for n, i in spec]
    assert g.values() != g2.values()


def test_gather_refuses_bad_indices_and_arrays():
    m = mujoco.MjModel.from_xml_path(builtin_scene())
    d = mujoco.MjData(m)
    with pytest.raises(GatherError, match="outside MjData.qpos"):
        Gather(d, [("qpos", m.nq)])
    with pytest.raises(GatherError, match="outside MjData.xpos"):
        Gather(d, [("xpos", -1)])
    with pytest.raises(GatherError, match="MjData.flags is not a C-contiguous float64"):
        Gather(_NotFloat(d), [("qpos", 0), ("flags", 0)])


class _NotFloat:
    """An MjData stand-in with an int array beside the real qpos."""

    def __init__(self, d) -> None:
        self.qpos = d.qpos
        self.flags = np.zeros(4, dtype=np.int32)
