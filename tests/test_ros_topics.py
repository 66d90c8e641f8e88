"""The standard ROS 2 topics beside the contract's own (``sinks/ros_topics.py``), read back by a
generic ROS 2 reader (``mcap-ros2-support``'s decoder, which knows nothing of ppc-mujoco)."""

import dataclasses
import re

import mujoco
import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from ppc_mujoco.simulation.engine import BLOCK, simulate
from ppc_mujoco.simulation.poses import PoseSampler
from ppc_mujoco.simulation.prepare import prepare
from ppc_mujoco.sinks.mcap import STEP_TOPIC, McapSink
from ppc_mujoco.sinks.ros_topics import PATH_STRIDE, RosTopics
from ppc_mujoco.spec.scenario import load_scenario

from .conftest import SCENARIOS
from .test_command_replay import MOCAP_BASE, keyframed_scenario


def _read(path):
    out: dict[str, list] = {}
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for schema, channel, message, decoded in reader.iter_decoded_messages(log_time_order=False):
            out.setdefault(channel.topic, []).append((schema.name, message.log_time, decoded))
    return out


def _matrix(t) -> np.ndarray:
    """A geometry_msgs/Transform as a 4x4 matrix."""
    x, y, z, w = t.rotation.x, t.rotation.y, t.rotation.z, t.rotation.w
    r = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                  [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                  [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
    out = np.eye(4)
    out[:3, :3] = r
    out[:3, 3] = [t.translation.x, t.translation.y, t.translation.z]
    return out


def _chain_to(frame: str, edges: dict[str, tuple[str, np.ndarray]]) -> np.ndarray:
    """world -> frame, composing the transforms parent -> child."""
    pose = np.eye(4)
    while frame != "world":
        parent, m = edges[frame]
        pose = m @ pose
        frame = parent
    return pose


@pytest.fixture(scope="module", params=["paper.yaml", "three_dof.yaml"])
def recorded(request, tmp_path_factory):
    scenario = load_scenario(SCENARIOS / request.param)
    scenario = dataclasses.replace(scenario, duration=1.5)
    path = tmp_path_factory.mktemp("ros") / "run.mcap"
    result = simulate(scenario, sinks=[McapSink(path)])
    return result, path, _read(path)


def test_joint_states_are_standard_messages_one_per_recorded_step(recorded):
    result, _, topics = recorded
    log = result.log
    states = topics["/joint_states"]
    steps = topics[STEP_TOPIC]
    assert len(states) == len(steps) == log.count
    assert {s for s, _, _ in states} == {"sensor_msgs/msg/JointState"}
    for i in (0, 1, log.count // 2, log.count - 1):
        _, log_time, js = states[i]
        assert log_time == steps[i][1] == round(log.t[i] * 1e9)
        assert js.header.stamp.sec * 10**9 + js.header.stamp.nanosec == log_time
        assert list(js.name) == list(result.setup.arm.joint_names)
        np.testing.assert_array_equal(js.position, log.q_true[i])
        np.testing.assert_array_equal(js.velocity, log.qdot[i])
        np.testing.assert_array_equal(js.effort, log.tau_acting[i])
    clock = topics["/clock"]
    assert len(clock) == log.count and clock[-1][2].clock.sec * 10**9 + clock[-1][2].clock.nanosec == clock[-1][1]


def test_end_effector_from_tf_equals_the_recorded_x(recorded):
    """Forward kinematics through /tf_static and /tf alone: world -> ... -> the site's frame
    gives the recorded x (the task axes of the site) at every recorded step, to 1e-9 m."""
    result, _, topics = recorded
    log = result.log
    assert {s for s, _, _ in topics["/tf"] + topics["/tf_static"]} == {"tf2_msgs/msg/TFMessage"}
    (_, t0, static), = topics["/tf_static"]
    assert t0 == 0
    fixed = {tr.child_frame_id: (tr.header.frame_id, _matrix(tr.transform)) for tr in static.transforms}
    tf = topics["/tf"]
    assert len(tf) == log.count
    site = static.transforms[-1].child_frame_id
    axes = list(result.setup.arm.task_axes)
    worst = 0.0
    for i, (_, log_time, msg) in enumerate(tf):
        edges = dict(fixed)
        for tr in msg.transforms:
            assert tr.header.stamp.sec * 10**9 + tr.header.stamp.nanosec == log_time
            edges[tr.child_frame_id] = (tr.header.frame_id, _matrix(tr.transform))
        ee = _chain_to(site, edges)[:3, 3]
        worst = max(worst, float(np.max(np.abs(ee[axes] - log.x_true[i]))))
        np.testing.assert_allclose(ee[axes], log.x[i], rtol=0, atol=1e-9)
    assert worst < 1e-9
    assert len(msg.transforms) >= log.q.shape[1]  # at least one moving body per controlled joint


def test_scene_has_the_arm_the_paths_and_the_bounds(recorded):
    result, _, topics = recorded
    log = result.log
    scene = topics["/ppc/scene"]
    (_, t0, arm), *blocks = scene
    assert t0 == 0 and all(mk.frame_locked for mk in arm.markers)
    moving = {tr.child_frame_id for tr in topics["/tf"][0][2].transforms}
    assert moving <= {mk.header.frame_id for mk in arm.markers}  # every moving body is drawn
    axes = list(result.setup.arm.task_axes)

    def points(marker):
        return np.array([[p.x, p.y, p.z] for p in marker.points])[:, axes]

    desired = np.concatenate([points(msg.markers[0]) for _, _, msg in blocks])
    travelled = np.concatenate([points(msg.markers[1]) for _, _, msg in blocks])
    # each block's strip starts at the previous block's last point: the strips add up to the
    # paths through every PATH_STRIDE-th recorded step of a block and its last
    keep = np.ones(len(desired), bool)
    ends = np.cumsum([len(msg.markers[0].points) for _, _, msg in blocks])[:-1]
    keep[ends] = False
    rows = np.concatenate([np.unique(np.append(np.arange(start, min(start + BLOCK, log.count), PATH_STRIDE),
                                               min(start + BLOCK, log.count) - 1)) for start in range(0, log.count, BLOCK)])
    np.testing.assert_array_equal(desired[keep], log.x_d[rows])
    np.testing.assert_array_equal(travelled[keep], log.x_true[rows])
    bounds = blocks[-1][2].markers[2]
    pts = points(bounds)
    np.testing.assert_allclose(pts.min(axis=0), log.x_d[-1] - log.delta[-1], atol=1e-12)
    np.testing.assert_allclose(pts.max(axis=0), log.x_d[-1] + log.delta[-1], atol=1e-12)


def test_templates_fill_the_same_bytes_as_the_serializer():
    """The per-step payloads filled by NumPy are the serializer's own, message by message."""
    from mcap_ros2._dynamic import serialize_dynamic

    from ppc_mujoco.sinks.ros_topics import DEFINITIONS, Template

    name = "sensor_msgs/msg/JointState"
    encode = serialize_dynamic(name, DEFINITIONS[name])[name]

    def make(f, i):
        return {"header": {"stamp": {"sec": i[0], "nanosec": i[1]}, "frame_id": "x"}, "name": ["a", "bc", "def"],
                "position": f[:3], "velocity": f[3:6], "effort": f[6:]}

    template = Template(encode, make, 9, 2)
    rng = np.random.default_rng(1)
    f8 = rng.normal(size=(20, 9))
    i4 = np.stack([rng.integers(0, 2**31 - 1, 20), rng.integers(0, 10**9, 20)], axis=1)
    rows = template.fill(f8, i4)
    for k in range(20):
        assert rows[k].tobytes() == encode(make(f8[k].tolist(), i4[k].tolist()))


@pytest.mark.parametrize("points", [1, 101, 102])
def test_the_block_markers_template_fills_the_same_bytes_as_the_serializer(points):
    """A block's ``/ppc/scene`` markers (both paths' stretch and the bounds' box) are filled
    into a template of their number of points: the serializer's own bytes for the same values."""
    from functools import partial

    from ppc_mujoco.sinks.ros_topics import _BOX_POINTS, _ENCODERS, Template, _scene

    encode = _ENCODERS["visualization_msgs/msg/MarkerArray"]
    template = Template(encode, partial(_scene, points), 6 * points + 3 * _BOX_POINTS, 8)
    rng = np.random.default_rng(points)
    f8 = rng.normal(size=(3, 6 * points + 3 * _BOX_POINTS))
    i4 = np.concatenate([rng.integers(0, 2**31 - 1, (3, 6)), rng.integers(0, 10**6, (3, 1)).repeat(2, axis=1)], axis=1)
    rows = template.fill(f8, i4)
    for k in range(3):
        assert rows[k].tobytes() == encode(_scene(points, f8[k].tolist(), i4[k].tolist()))


def test_foxglove_layout_names_only_topics_and_fields_the_recording_has(recorded, root):
    """Every panel of ``foxglove/ppc_paper_layout.json`` against a recording: each plotted
    path is a field (and an index in range) of a message on that topic, the raw-message
    panel's topic is there, and the 3D panel shows topics of the file in a frame of its /tf."""
    import json
    import re

    result, path, topics = recorded
    with open(path, "rb") as f:
        channels = {c.topic for c in make_reader(f).get_summary().channels.values()}
    if result.setup.scenario.name != "paper":
        pytest.skip("the layout is the paper's")
    doc = json.loads((root / "foxglove" / "ppc_paper_layout.json").read_text())
    kinds = set()
    for panel, cfg in doc["configById"].items():
        kinds.add(panel.split("!")[0])
        paths = [p["value"] for p in cfg.get("paths", [])] + ([cfg["xAxisPath"]["value"]] if "xAxisPath" in cfg else [])
        for path in paths:
            m = re.fullmatch(r"(/[a-z_/]+)\.([a-z_]+)(?:\[(\d+)\])?(\.@negative)?", path)
            assert m and m.group(1) in topics, (panel, path)
            msg = topics[m.group(1)][-1][2]
            value = getattr(msg, m.group(2))
            if m.group(3) is None:
                assert isinstance(value, float), (panel, path)
            else:
                assert int(m.group(3)) < len(value), (panel, path)
        if "topicPath" in cfg:
            assert cfg["topicPath"] in channels, panel
        if panel.startswith("3D!"):
            assert cfg["topics"] and set(cfg["topics"]) <= set(topics), panel
            frames = {tr.header.frame_id for tr in topics["/tf"][0][2].transforms}
            assert cfg["followTf"] in frames, panel
    assert {"3D", "Plot", "RawMessages"} <= kinds
    plotted = {p["value"] for cfg in doc["configById"].values() for p in cfg.get("paths", [])}
    # the paper's figures: both errors against +-rho(t), phi_hat, u, tau, kappa, V
    for field in ("e_true[0]", "e_true[1]", "delta[0]", "delta[1]", "phi_hat[0]", "u[0]", "tau_acting[0]", "kappa[0]",
                  "lyapunov"):
        assert f"/ppc/step.{field}" in plotted, field


def _frames_by_numpy(xpos: np.ndarray, xquat: np.ndarray, moving: np.ndarray, parents: np.ndarray):
    """The moving bodies in their parents' frames by NumPy's quaternion algebra (``/tf``'s
    formulas before they were compiled): the reference for the bits."""
    def qmul(a, b):
        aw, ax, ay, az = np.moveaxis(a, -1, 0)
        bw, bx, by, bz = np.moveaxis(b, -1, 0)
        return np.stack([aw * bw - ax * bx - ay * by - az * bz, aw * bx + ax * bw + ay * bz - az * by,
                         aw * by - ax * bz + ay * bw + az * bx, aw * bz + ax * by - ay * bx + az * bw], axis=-1)

    def qrot(q, v):
        w, u = q[..., :1], q[..., 1:]
        t = 2.0 * np.cross(u, v)
        return v + w * t + np.cross(u, t)

    inv = xquat[:, parents] * np.array([1.0, -1.0, -1.0, -1.0])
    return qrot(inv, xpos[:, moving] - xpos[:, parents]), qmul(inv, xquat[:, moving])


class NoChannels:
    """``RosTopics``' writer, keeping nothing."""

    def register_schema(self, *a):
        return 1

    def register_channel(self, *a):
        return 1

    def add_message(self, *a):
        pass


@pytest.mark.parametrize("name", ["paper.yaml", "three_dof.yaml", "three_link_redundant.yaml", "ur5e.yaml", "panda.yaml"])
def test_tf_frames_compiled_are_the_bits_of_the_quaternion_algebra(name):
    """``/tf``'s poses in the parents' frames, computed in the compiled ``PoseSampler`` beside
    ``mj_kinematics``, are bit for bit what NumPy's quaternion algebra makes of MuJoCo's world
    poses (so the recordings' bytes do not move), at random configurations."""
    setup = prepare(load_scenario(SCENARIOS / name))
    arm, model = setup.arm, setup.arm.model

    topics = RosTopics(NoChannels(), setup)
    rng = np.random.default_rng(7)
    q = rng.uniform(-3.0, 3.0, (500, len(arm.qpos_adr)))
    pos, quat, site = topics.poses(q)
    start = topics.poses.qpos_start
    xpos, xquat, xsite = PoseSampler(model, arm.qpos_adr, np.arange(model.nbody), arm.site_id, start)(q)
    ref_pos, ref_quat = _frames_by_numpy(xpos, xquat, topics.moving, topics.parents)
    assert pos.tobytes() == ref_pos.tobytes() and quat.tobytes() == ref_quat.tobytes()
    assert site.tobytes() == xsite.tobytes()


#: Free, ball and slide joints, offsets and quaternions, a joint-less (welded) body between
#: two moving ones, and a mocap body: what the shipped arms do not all have.
_JOINTS_OF_EVERY_KIND = """
<mujoco>
  <worldbody>
    <body name="floating" pos="0.3 -0.2 1.0" quat="0.7 0.1 -0.5 0.3">
      <freejoint/>
      <geom size="0.1"/>
      <body name="ball" pos="0.1 0.2 -0.3" quat="0.2 0.9 0.1 -0.3">
        <joint type="ball"/>
        <geom size="0.05"/>
        <body name="slider" pos="0 0.1 0.05" euler="30 -40 70">
          <joint type="slide" axis="0.3 0.5 -0.8"/>
          <geom size="0.05"/>
          <body name="welded" pos="0.05 0.02 0.3" quat="0.5 0.5 -0.5 0.5">
            <geom size="0.02"/>
            <body name="hinged" pos="0.2 0 0" euler="10 20 30">
              <joint type="hinge" axis="0.1 0.9 0.4"/>
              <geom size="0.02"/>
              <site name="tip" pos="0.1 0 0"/>
            </body>
          </body>
        </body>
      </body>
    </body>
    <body name="mocap" mocap="true" pos="1 2 3" quat="0.3 0.4 0.5 0.6"><geom size="0.1" contype="0" conaffinity="0"/></body>
  </worldbody>
</mujoco>"""


def _frames_by_mujoco(model: mujoco.MjModel, qpos: np.ndarray, moving: np.ndarray, parents: np.ndarray):
    """Each body of ``moving`` in its parent's frame, composed with MuJoCo's own quaternion
    functions from its ``xpos`` / ``xquat`` after ``mj_kinematics`` at ``qpos``."""
    d = mujoco.MjData(model)
    d.qpos[:] = qpos
    mujoco.mj_kinematics(model, d)
    pos, quat = np.zeros((len(moving), 3)), np.zeros((len(moving), 4))
    for k, (b, f) in enumerate(zip(moving, parents)):
        inv = np.zeros(4)
        mujoco.mju_negQuat(inv, d.xquat[f])
        mujoco.mju_rotVecQuat(pos[k], d.xpos[b] - d.xpos[f], inv)
        mujoco.mju_mulQuat(quat[k], inv, d.xquat[b])
    return pos, quat


def test_tf_frames_are_mujocos_poses_composed_on_joints_of_every_kind():
    """The compiled parents' frames (``PoseSampler(frames=...)``, ``/tf``) against MuJoCo's
    own composition of its world poses, on a model with free, ball and slide joints, rotated
    offsets, a welded body between moving ones and a mocap body: the hinge and slide joints
    set by the rows, the free and ball joints at a random start state."""
    model = mujoco.MjModel.from_xml_string(_JOINTS_OF_EVERY_KIND)
    rng = np.random.default_rng(11)
    start = model.qpos0.copy()
    start[:3] = rng.normal(size=3)
    start[3:7], start[7:11] = (q / np.linalg.norm(q) for q in rng.normal(size=(2, 4)))
    arm = [j for j in range(model.njnt) if model.jnt_type[j] in (mujoco.mjtJoint.mjJNT_HINGE, mujoco.mjtJoint.mjJNT_SLIDE)]
    adr = model.jnt_qposadr[arm]
    moving = np.array([b for b in range(1, model.nbody) if model.body_jntnum[b] > 0 or model.body_mocapid[b] >= 0])
    parents = model.body_parentid[moving]
    assert mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "welded") in parents  # a joint-less parent
    q = rng.uniform(-2.0, 2.0, (20, len(adr)))
    pos, quat, _ = PoseSampler(model, adr, moving, 0, start, frames=parents)(q)
    for r in range(len(q)):
        qpos = start.copy()
        qpos[adr] = q[r]
        want_pos, want_quat = _frames_by_mujoco(model, qpos, moving, parents)
        np.testing.assert_allclose(pos[r], want_pos, rtol=0, atol=1e-12)
        np.testing.assert_allclose(quat[r], want_quat, rtol=0, atol=1e-12)


@pytest.mark.parametrize("name", ["ur5e.yaml", "panda.yaml", "jaco_arm.yaml", "reacher.yaml", "three_link_redundant.yaml"])
def test_tf_frames_of_the_shipped_arms_are_mujocos_poses_composed(name):
    """``RosTopics``' frames (its moving bodies, their parents, its sampler at the start state)
    against MuJoCo's own composition, on the shipped arms (welded links, offsets, quaternions)."""
    setup = prepare(load_scenario(SCENARIOS / name))
    arm, model = setup.arm, setup.arm.model

    topics = RosTopics(NoChannels(), setup)
    q = np.random.default_rng(13).uniform(-3.0, 3.0, (10, len(arm.qpos_adr)))
    pos, quat, _ = topics.poses(q)
    for r in range(len(q)):
        qpos = topics.poses.qpos_start.copy()
        qpos[arm.qpos_adr] = q[r]
        want_pos, want_quat = _frames_by_mujoco(model, qpos, topics.moving, topics.parents)
        np.testing.assert_allclose(pos[r], want_pos, rtol=0, atol=1e-12)
        np.testing.assert_allclose(quat[r], want_quat, rtol=0, atol=1e-12)


@pytest.mark.parametrize("change, named", [
    ({"frames": [0, 1]}, "2 frames for 3 bodies"), ({"frames": [0, 1, 99]}, "frames must be ids in [-1,"),
    ({"bodies": [1, 2, -1]}, "bodies must be ids in [0,"), ({"site": 7}, "site 7 is not a site id"),
    ({"qpos_adr": [0, 40]}, "qpos_adr must be ids in [0,"), ({"qpos_start": np.zeros(3)}, "qpos_start has shape (3,)"),
])
def test_the_compiled_pose_sampler_refuses_ids_it_would_read_out_of_bounds(change, named):
    """The sampler indexes MuJoCo's arrays in compiled code with no bounds check: an id out of
    range is refused when it is made, not read as another array's memory."""
    model = mujoco.MjModel.from_xml_string(_JOINTS_OF_EVERY_KIND)
    args = {"qpos_adr": [0, 1], "bodies": [1, 2, 3], "site": 0, "qpos_start": None, "frames": None, **change}
    with pytest.raises(ValueError, match=re.escape(named)):
        PoseSampler(model, args["qpos_adr"], args["bodies"], args["site"], args["qpos_start"], frames=args["frames"])
    sampler = PoseSampler(model, [0, 1], [1, 2, 3], 0)
    with pytest.raises(ValueError, match=re.escape("expected (rows, 2)")):
        sampler(np.zeros((4, 3)))


def test_tf_of_an_arm_on_a_keyframe_s_mocap_base_puts_the_base_where_the_keyframe_has_it(tmp_path):
    """A mocap base that the start keyframe moves (``mpos``): ``/tf``'s base frame, and the site,
    are at the keyframe's pose, where the run's base is, not at the model's ``pos``."""
    setup = prepare(load_scenario(keyframed_scenario(tmp_path, MOCAP_BASE, duration=0.01)))
    topics = RosTopics(NoChannels(), setup)
    base = mujoco.mj_name2id(setup.arm.model, mujoco.mjtObj.mjOBJ_BODY, "base")
    pos, _, site = topics.poses(np.array([[0.3, 1.5]]))
    np.testing.assert_array_equal(pos[0][list(topics.moving).index(base)], [0.1, -0.05, 0.0])
    data = mujoco.MjData(setup.arm.model)
    setup.arm.reset(data, setup.scenario.q0)
    mujoco.mj_forward(setup.arm.model, data)
    np.testing.assert_allclose(site[0], data.site_xpos[setup.arm.site_id], rtol=0, atol=1e-15)
