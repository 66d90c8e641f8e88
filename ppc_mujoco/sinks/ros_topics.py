"""Standard ROS 2 topics beside the contract's own, so that Foxglove's 3D panel, RViz-style
tools and ``ros2 bag`` consumers can draw the arm from a recording.

All are made from the one step record (``/ppc/step``'s columns, as the MCAP sink receives
them), one message per recorded step unless said otherwise, with the log time and the header
stamps of that step (simulation time, see *Time* below):

* ``/joint_states`` (``sensor_msgs/msg/JointState``): the controlled joints' names, their
  true angles ``q_true``, velocities ``qdot`` and the acting force ``tau_acting``.
* ``/tf`` (``tf2_msgs/msg/TFMessage``): every body of the model that moves relative to its
  parent, as the transform from its parent body's frame (``world`` for the root), from
  MuJoCo's poses: ``mj_kinematics`` (``simulation.poses.PoseSampler``, compiled, on an
  ``MjData`` of its own) with the controlled joints at ``q_true`` and the others at the start
  state (held joints stay there).
* ``/tf_static`` (once, at time 0): the bodies fixed to their parent, and the end-effector
  site as a frame of its own in its body (its name in the model), so that composing
  ``world -> ... -> site`` gives the end effector (tested against the recorded ``x``).
* ``/clock`` (``rosgraph_msgs/msg/Clock``): the simulation time of each recorded step.
* ``/ppc/scene`` (``visualization_msgs/msg/MarkerArray``): at time 0, the arm's geoms (sphere,
  capsule, ellipsoid, cylinder, box) as markers locked to their bodies' frames; then, once a
  block of steps, the desired path and the travelled one of the block (line strips in
  ``world`` through every ``PATH_STRIDE``-th step and the block's last, that add up to the
  whole paths) and the bounds at the block's last step: the box
  ``x_d - delta .. x_d + delta_lower_factor * delta`` the end effector must stay in.

*Time*: log times and stamps are the simulation time from 0 (the contract's convention, as
ROS's ``use_sim_time`` with ``/clock``); a recording is the same file whenever it is made.

Messages are serialized by ``mcap-ros2-support``'s dynamic serializer from the standard
message definitions below (the text a ROS 2 bag stores as the schema). The per-step ones have
one layout for a whole run, so each is serialized once as a template (``Template``: the
serializer's bytes with marked values) whose numbers NumPy then fills in for a block of steps
at once (tested byte for byte against the serializer), and the MCAP sink adds them with its
bulk writer: Python per message would make a recorded run ten times slower. The block's
markers too are a template, one per number of points in the paths' stretch (a block of 1000
steps has 101 or 102: serializing their dicts each block cost as much as the rest of the
MCAP sink).
"""

from __future__ import annotations

from collections.abc import Callable
from functools import partial
from typing import Any, Protocol

import mujoco
import numpy as np
from mcap_ros2._dynamic import serialize_dynamic

from ..simulation.poses import PoseSampler
from ..simulation.prepare import RunSetup
from .mcap_writer import Messages

__all__ = [
    "JOINT_STATES_TOPIC", "TF_TOPIC", "TF_STATIC_TOPIC", "CLOCK_TOPIC", "SCENE_TOPIC", "DEFINITIONS", "RosTopics",
    "WORLD_FRAME", "MessageWriter",
]

JOINT_STATES_TOPIC = "/joint_states"
TF_TOPIC = "/tf"
TF_STATIC_TOPIC = "/tf_static"
CLOCK_TOPIC = "/clock"
SCENE_TOPIC = "/ppc/scene"
WORLD_FRAME = "world"

_SEP = "=" * 80 + "\n"


def _definition(main: str, *deps: str) -> str:
    """A message definition with its dependencies, as ROS 2 bags store it."""
    return main + "".join(_SEP + f"MSG: {name}\n" + _MSGS[name] for name in deps)


_MSGS = {
    "builtin_interfaces/Time": "int32 sec\nuint32 nanosec\n",
    "builtin_interfaces/Duration": "int32 sec\nuint32 nanosec\n",
    "std_msgs/Header": "builtin_interfaces/Time stamp\nstring frame_id\n",
    "std_msgs/ColorRGBA": "float32 r\nfloat32 g\nfloat32 b\nfloat32 a\n",
    "geometry_msgs/Vector3": "float64 x\nfloat64 y\nfloat64 z\n",
    "geometry_msgs/Point": "float64 x\nfloat64 y\nfloat64 z\n",
    "geometry_msgs/Quaternion": "float64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n",
    "geometry_msgs/Pose": "geometry_msgs/Point position\ngeometry_msgs/Quaternion orientation\n",
    "geometry_msgs/Transform": "geometry_msgs/Vector3 translation\ngeometry_msgs/Quaternion rotation\n",
    "geometry_msgs/TransformStamped": "std_msgs/Header header\nstring child_frame_id\ngeometry_msgs/Transform transform\n",
    "visualization_msgs/Marker": (
        "int32 ARROW=0\nint32 CUBE=1\nint32 SPHERE=2\nint32 CYLINDER=3\nint32 LINE_STRIP=4\nint32 LINE_LIST=5\n"
        "int32 CUBE_LIST=6\nint32 SPHERE_LIST=7\nint32 POINTS=8\nint32 TEXT_VIEW_FACING=9\nint32 MESH_RESOURCE=10\n"
        "int32 TRIANGLE_LIST=11\nint32 ADD=0\nint32 MODIFY=0\nint32 DELETE=2\nint32 DELETEALL=3\n"
        "std_msgs/Header header\nstring ns\nint32 id\nint32 type\nint32 action\ngeometry_msgs/Pose pose\n"
        "geometry_msgs/Vector3 scale\nstd_msgs/ColorRGBA color\nbuiltin_interfaces/Duration lifetime\n"
        "bool frame_locked\ngeometry_msgs/Point[] points\nstd_msgs/ColorRGBA[] colors\nstring text\n"
        "string mesh_resource\nbool mesh_use_embedded_materials\n"),
}

#: The standard definitions (ROS 2 ``sensor_msgs``, ``tf2_msgs``, ``rosgraph_msgs``,
#: ``visualization_msgs``), by schema name.
DEFINITIONS = {
    "sensor_msgs/msg/JointState": _definition(
        "std_msgs/Header header\nstring[] name\nfloat64[] position\nfloat64[] velocity\nfloat64[] effort\n",
        "std_msgs/Header", "builtin_interfaces/Time"),
    "tf2_msgs/msg/TFMessage": _definition(
        "geometry_msgs/TransformStamped[] transforms\n", "geometry_msgs/TransformStamped", "std_msgs/Header",
        "builtin_interfaces/Time", "geometry_msgs/Transform", "geometry_msgs/Vector3", "geometry_msgs/Quaternion"),
    "rosgraph_msgs/msg/Clock": _definition("builtin_interfaces/Time clock\n", "builtin_interfaces/Time"),
    "visualization_msgs/msg/MarkerArray": _definition(
        "visualization_msgs/Marker[] markers\n", "visualization_msgs/Marker", "std_msgs/Header",
        "builtin_interfaces/Time", "geometry_msgs/Pose", "geometry_msgs/Point", "geometry_msgs/Quaternion",
        "geometry_msgs/Vector3", "std_msgs/ColorRGBA", "builtin_interfaces/Duration"),
}

class MessageWriter(Protocol):
    """What the topics are written into: ``mcap.writer.Writer``, or the live stream's channels."""

    def register_schema(self, name: str, encoding: str, data: bytes) -> int: ...
    def register_channel(self, topic: str, message_encoding: str, schema_id: int) -> int: ...
    def add_message(self, channel_id: int, log_time: int, data: bytes, publish_time: int, sequence: int) -> None: ...


_TOPICS = {
    JOINT_STATES_TOPIC: "sensor_msgs/msg/JointState",
    TF_TOPIC: "tf2_msgs/msg/TFMessage",
    TF_STATIC_TOPIC: "tf2_msgs/msg/TFMessage",
    CLOCK_TOPIC: "rosgraph_msgs/msg/Clock",
    SCENE_TOPIC: "visualization_msgs/msg/MarkerArray",
}

_ENCODERS = {name: serialize_dynamic(name, text)[name] for name, text in DEFINITIONS.items()}

# visualization_msgs/Marker types
_CUBE, _SPHERE, _CYLINDER, _LINE_STRIP, _LINE_LIST = 1, 2, 3, 4, 5
_DESIRED_RGBA = (0.1, 0.8, 0.2, 1.0)
_TRAVELLED_RGBA = (0.9, 0.1, 0.1, 1.0)
_BOUNDS_RGBA = (0.6, 0.6, 0.6, 1.0)
_LINE_WIDTH = 0.004
#: The paths' line strips take every PATH_STRIDE-th recorded step (and each block's last):
#: 100 points a second at 1 kHz, as smooth as the eye sees and ten times less to serialize.
PATH_STRIDE = 10


def _stamp(ns: int) -> dict[str, int]:
    return {"sec": int(ns // 1_000_000_000), "nanosec": int(ns % 1_000_000_000)}


def _header(ns: int, frame: str = "") -> dict[str, Any]:
    return {"stamp": _stamp(ns), "frame_id": frame}


def _xyz(v) -> dict[str, float]:
    return {"x": float(v[0]), "y": float(v[1]), "z": float(v[2])}


def _quat(wxyz) -> dict[str, float]:
    """MuJoCo's ``w x y z`` as ROS's ``x y z w``."""
    return {"x": float(wxyz[1]), "y": float(wxyz[2]), "z": float(wxyz[3]), "w": float(wxyz[0])}


def _rgba(c) -> dict[str, float]:
    return {"r": float(c[0]), "g": float(c[1]), "b": float(c[2]), "a": float(c[3])}


def _transform(ns: int, parent: str, child: str, pos, wxyz) -> dict[str, Any]:
    return {"header": _header(ns, parent), "child_frame_id": child,
            "transform": {"translation": _xyz(pos), "rotation": _quat(wxyz)}}


def _marker(ns: int, frame: str, space: str, ident: int, kind: int, *, pos=(0.0, 0.0, 0.0),
            wxyz=(1.0, 0.0, 0.0, 0.0), scale=(1.0, 1.0, 1.0), rgba=(1.0, 1.0, 1.0, 1.0), points=(),
            locked: bool = False) -> dict[str, Any]:
    return {"header": _header(ns, frame), "ns": space, "id": ident, "type": kind, "action": 0,
            "pose": {"position": _xyz(pos), "orientation": _quat(wxyz)}, "scale": _xyz(scale),
            "color": _rgba(rgba), "lifetime": {"sec": 0, "nanosec": 0}, "frame_locked": locked,
            "points": [_xyz(p) for p in points], "colors": [], "text": "", "mesh_resource": "",
            "mesh_use_embedded_materials": False}


def _edge_corners() -> np.ndarray:
    """The corners (numbered by their bits: bit a set = the high side on axis a) at the ends
    of the box's 12 edges, as a LINE_LIST's 24 points: each corner with each neighbour above it."""
    return np.array([c for i in range(8) for a in range(3) if i | (1 << a) != i for c in (i, i | (1 << a))])


#: Of each of the box's 24 edge points, whether it is on the high side on each axis.
_EDGE_HIGH = ((_edge_corners()[:, None] >> np.arange(3)) & 1).astype(bool)


def _box_edges(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """The 12 edges of the box ``lo..hi`` as 24 points ``(24, 3)`` (a LINE_LIST)."""
    return np.where(_EDGE_HIGH, hi, lo)


def _geom_marker(model: mujoco.MjModel, g: int, frame: str) -> dict[str, Any] | None:
    """One geom as a marker in its body's frame (None for planes, meshes, hfields)."""
    kind, size = int(model.geom_type[g]), model.geom_size[g]
    G = mujoco.mjtGeom
    if kind == G.mjGEOM_SPHERE:
        mk, scale = _SPHERE, 2 * size[[0, 0, 0]]
    elif kind == G.mjGEOM_ELLIPSOID:
        mk, scale = _SPHERE, 2 * size[:3]
    elif kind in (G.mjGEOM_CAPSULE, G.mjGEOM_CYLINDER):
        # a capsule drawn as its cylinder (a marker has no rounded ends)
        mk, scale = _CYLINDER, np.array([2 * size[0], 2 * size[0], 2 * size[1]])
    elif kind == G.mjGEOM_BOX:
        mk, scale = _CUBE, 2 * size[:3]
    else:
        return None
    return _marker(0, frame, "arm", g, mk, pos=model.geom_pos[g], wxyz=model.geom_quat[g], scale=scale,
                   rgba=model.geom_rgba[g], locked=True)


class Template:
    """A message of one fixed layout, serialized once by ``encode`` with marked values, whose
    float64 and int32/uint32 slots are then filled for many messages at once.

    ``make(f8, i4)`` builds the message from ``f8`` floats and ``i4`` integers (in the order
    ``fill`` takes their columns); each marked value is found exactly once in the bytes."""

    def __init__(self, encode: Callable[[dict], bytes], make: Callable[[list, list], dict], n_f8: int, n_i4: int):
        f8 = [_mark_f8(k) for k in range(n_f8)]
        i4 = [_mark_i4(k) for k in range(n_i4)]
        raw = encode(make(f8, i4))
        self.size = len(raw)
        # CDR puts every float64 and int32 of a message at a multiple of 4 (of 8 after the 4-byte
        # header): the message is filled as 4-byte words, padded to whole words
        self.words = words = np.frombuffer(raw + bytes(-len(raw) % 4), "<u4")
        follows = np.append(words[1:] == _F8_MARK_HIGH, False)
        f8_at = _marked(words, ((words & 0xFF0000FF) == _F8_MARK_LOW) & follows, (words >> 8) & 0xFFFF, n_f8)
        self.f8_words = (f8_at[:, None] + np.arange(2)).ravel()
        self.i4_words = _marked(words, (words & 0xFFFF00FF) == _I4_MARK, (words >> 8) & 0xFF, n_i4)

    def fill(self, f8: np.ndarray, i4: np.ndarray) -> np.ndarray:
        """``(N, L)`` uint8 payloads from ``f8`` ``(N, n_f8)`` and ``i4`` ``(N, n_i4)``."""
        n = len(f8) if len(self.f8_words) else len(i4)
        out = np.empty((n, len(self.words)), dtype="<u4")
        out[:] = self.words
        if len(self.f8_words):
            out[:, self.f8_words] = np.ascontiguousarray(f8, dtype="<f8").view("<u4").reshape(n, -1)
        if len(self.i4_words):
            out[:, self.i4_words] = np.asarray(i4).astype("<u4")
        return out.view(np.uint8)[:, :self.size]


def _mark_f8(k: int) -> float:
    return float(np.frombuffer(bytes([0x5A, k & 0xFF, k >> 8, 0xA5, 0x3C, 0xC3, 0x7E, 0x41]), "<f8")[0])


def _mark_i4(k: int) -> int:
    return int.from_bytes(bytes([0xE7, k & 0xFF, 0x5B, 0x6D]), "little")


# The marks as little-endian 4-byte words: a float64 mark's low word (its number k in the
# middle bytes) and high word, an integer mark's word (k in its second byte).
_F8_MARK_LOW, _F8_MARK_HIGH, _I4_MARK = 0xA500005A, 0x417EC33C, 0x6D5B00E7


def _marked(words: np.ndarray, hit: np.ndarray, number: np.ndarray, count: int) -> np.ndarray:
    """The word index of marks 0 .. ``count - 1`` from the words where ``hit`` and each hit's
    mark ``number``: each must be found exactly once, and at a multiple of 4 bytes (a mark
    elsewhere is not a whole word, so it is not found)."""
    at = np.flatnonzero(hit)
    found = number[at]
    if len(at) != count or not np.array_equal(np.sort(found), np.arange(count)):
        raise ValueError("a template's marked value is not found exactly once at a multiple of 4 bytes")
    return at[np.argsort(found)].astype(np.int64)


def _split_ns(ns: np.ndarray) -> np.ndarray:
    """``(N,)`` ns to ``(N, 2)`` (sec, nanosec)."""
    ns = np.asarray(ns, dtype=np.int64)
    return np.stack([ns // 1_000_000_000, ns % 1_000_000_000], axis=1)


class RosTopics:
    """The standard topics of a run, written into the MCAP sink's ``Writer`` (or the live
    stream's channels): the constructor registers the channels and writes what is static;
    ``messages`` makes each block's messages in the sink's thread (``mcap_writer.Messages``,
    one per topic) for the sink to add (the MCAP sink: together with the block's steps, in one
    ``mcap_writer.add_messages``)."""

    def __init__(self, writer: MessageWriter, ctx: RunSetup):
        self.writer = writer
        arm = ctx.arm
        self.model = model = arm.model
        start = mujoco.MjData(model)
        arm.reset(start, arm.start_q0())
        self.site = int(arm.site_id)
        names = list(arm.joint_names)
        n = len(names)
        self.axes = np.asarray(arm.task_axes)
        self.lower = np.asarray(ctx.scenario.bounds.lower, dtype=float) * np.ones(len(self.axes))
        self.frames = [WORLD_FRAME if b == 0 else (mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, b) or f"body{b}")
                       for b in range(model.nbody)]
        self.moving = np.array([b for b in range(1, model.nbody) if model.body_jntnum[b] > 0 or model.body_mocapid[b] >= 0],
                               dtype=int)
        self.parents = np.asarray(model.body_parentid[self.moving], dtype=int)
        # the moving bodies' poses in their parents' frames at each recorded q_true, the other
        # joints at the start state (compiled, on an MjData of its own: the sink's thread only)
        self.poses = PoseSampler(model, arm.qpos_adr, self.moving, self.site, start.qpos, frames=self.parents,
                                 mocap_start=(start.mocap_pos, start.mocap_quat))
        self.channels = {}
        for topic, name in _TOPICS.items():
            schema = writer.register_schema(name, "ros2msg", DEFINITIONS[name].encode())
            self.channels[topic] = writer.register_channel(topic, "cdr", schema)
        self.seq = dict.fromkeys(_TOPICS, 0)
        pairs = list(zip(self.moving.tolist(), self.parents.tolist()))
        self.templates = {
            JOINT_STATES_TOPIC: Template(_ENCODERS[_TOPICS[JOINT_STATES_TOPIC]], lambda f, i: {
                "header": {"stamp": {"sec": i[0], "nanosec": i[1]}, "frame_id": ""}, "name": names,
                "position": f[:n], "velocity": f[n:2 * n], "effort": f[2 * n:]}, 3 * n, 2),
            TF_TOPIC: Template(_ENCODERS[_TOPICS[TF_TOPIC]], lambda f, i: {"transforms": [
                {"header": {"stamp": {"sec": i[2 * k], "nanosec": i[2 * k + 1]}, "frame_id": self.frames[p]},
                 "child_frame_id": self.frames[b],
                 "transform": {"translation": dict(zip("xyz", f[7 * k:7 * k + 3])),
                               "rotation": dict(zip("xyzw", f[7 * k + 3:7 * k + 7]))}}
                for k, (b, p) in enumerate(pairs)]}, 7 * len(pairs), 2 * len(pairs)),
            CLOCK_TOPIC: Template(_ENCODERS[_TOPICS[CLOCK_TOPIC]], lambda f, i: {"clock": {"sec": i[0], "nanosec": i[1]}},
                                  0, 2),
        }
        self.scenes: dict[int, Template] = {}  # the block's markers, by the paths' number of points
        self.blocks = 0
        self.last: dict[str, np.ndarray] | None = None
        self._begin()

    def _add(self, topic: str, ns: int, msg: dict[str, Any]) -> bytes:
        payload = _ENCODERS[_TOPICS[topic]](msg)
        self.writer.add_message(self.channels[topic], ns, payload, ns, self.seq[topic])
        self.seq[topic] += 1
        return payload

    def repeat_static(self, ns: int) -> None:
        """The messages of time 0 (``/tf_static``, the arm's markers) again at ``ns``: a live
        stream keeps no history, so a client that came late gets them too."""
        for topic, payload in self.static:
            self.writer.add_message(self.channels[topic], ns, payload, ns, self.seq[topic])
            self.seq[topic] += 1

    def _messages(self, topic: str, stamps: np.ndarray, payloads: np.ndarray) -> Messages:
        group = Messages(self.channels[topic], stamps, payloads, self.seq[topic])
        self.seq[topic] += len(payloads)
        return group

    def _begin(self) -> None:
        model = self.model
        moving = set(self.moving.tolist())
        static = [_transform(0, self.frames[int(model.body_parentid[b])], self.frames[b], model.body_pos[b],
                             model.body_quat[b]) for b in range(1, model.nbody) if b not in moving]
        site_name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_SITE, self.site) or "end_effector"
        body = int(model.site_bodyid[self.site])
        static.append(_transform(0, self.frames[body], site_name, model.site_pos[self.site], model.site_quat[self.site]))
        geoms = [m for g in range(model.ngeom) if model.geom_rgba[g][3] > 0
                 if (m := _geom_marker(model, g, self.frames[int(model.geom_bodyid[g])])) is not None]
        self.static = [(TF_STATIC_TOPIC, self._add(TF_STATIC_TOPIC, 0, {"transforms": static})),
                       (SCENE_TOPIC, self._add(SCENE_TOPIC, 0, {"markers": geoms}))]

    def messages(self, block: dict[str, np.ndarray], stamps: np.ndarray) -> list[Messages]:
        """The block's messages, in the order they are written: one per step of ``block`` on
        each per-step topic, then the block's markers (one message); each topic's sequence
        counted on."""
        N = len(stamps)
        if N == 0:
            return []
        secs = _split_ns(stamps)
        out = [self._messages(JOINT_STATES_TOPIC, stamps, self.templates[JOINT_STATES_TOPIC].fill(
            np.hstack([block["q_true"], block["qdot"], block["tau_acting"]]), secs))]
        # each moving body in its parent's frame, from MuJoCo's mj_kinematics at each row
        pos, quat, site = self.poses(block["q_true"])
        quat = quat[..., [1, 2, 3, 0]]  # ROS order x y z w
        out.append(self._messages(TF_TOPIC, stamps, self.templates[TF_TOPIC].fill(
            np.concatenate([pos, quat], axis=2).reshape(N, -1), np.tile(secs, (1, len(self.moving))))))
        out.append(self._messages(CLOCK_TOPIC, stamps, self.templates[CLOCK_TOPIC].fill(np.zeros((N, 0)), secs)))
        out.append(self._markers(block, stamps, site))
        return out

    def _markers(self, block: dict[str, np.ndarray], stamps: np.ndarray, sites: np.ndarray) -> Messages:
        """The block's stretch of both paths (joined to the previous block's) and the bounds."""
        rows = np.arange(0, len(stamps), PATH_STRIDE)
        if rows[-1] != len(stamps) - 1:
            rows = np.append(rows, len(stamps) - 1)
        desired, travelled = sites[rows], sites[rows]
        desired[:, self.axes] = block["x_d"][rows]
        travelled[:, self.axes] = block["x_true"][rows]
        if self.last is not None:
            desired = np.vstack([self.last["desired"], desired])
            travelled = np.vstack([self.last["travelled"], travelled])
        self.last = {"desired": desired[-1:], "travelled": travelled[-1:]}
        ns = int(stamps[-1])
        centre = desired[-1]
        lo, hi = centre.copy(), centre.copy()
        lo[self.axes] -= block["delta"][-1]
        hi[self.axes] += self.lower * block["delta"][-1]
        k = len(desired)
        template = self.scenes.get(k)
        if template is None:
            template = self.scenes[k] = Template(_ENCODERS[_TOPICS[SCENE_TOPIC]], partial(_scene, k), 6 * k + 3 * _BOX_POINTS,
                                                 2 * 3 + 2)
        f8 = np.concatenate([desired.ravel(), travelled.ravel(), _box_edges(lo, hi).ravel()])
        i4 = np.concatenate([np.tile(_split_ns(np.array([ns]))[0], 3), [self.blocks, self.blocks]])
        self.blocks += 1
        return self._messages(SCENE_TOPIC, np.array([ns], dtype=np.int64), template.fill(f8[None], i4[None]))


#: Points of the bounds' box as a LINE_LIST: its 12 edges.
_BOX_POINTS = 24


def _scene(k: int, f8: list, i4: list) -> dict[str, Any]:
    """A block's markers (``RosTopics._markers``) of paths of ``k`` points: ``f8`` the desired
    path's points, the travelled one's and the box's edges (x y z each), ``i4`` the three
    markers' stamps (sec, nanosec each) and the paths' ids (the block's number); as ``visualization_msgs/MarkerArray``."""
    width = (_LINE_WIDTH, 0.0, 0.0)

    def points(at: int, count: int) -> list:
        return [f8[at + 3 * p:at + 3 * p + 3] for p in range(count)]

    markers = [
        _marker(0, WORLD_FRAME, "desired path", 0, _LINE_STRIP, scale=width, rgba=_DESIRED_RGBA, points=points(0, k)),
        _marker(0, WORLD_FRAME, "travelled path", 0, _LINE_STRIP, scale=width, rgba=_TRAVELLED_RGBA,
                points=points(3 * k, k)),
        _marker(0, WORLD_FRAME, "bounds", 0, _LINE_LIST, scale=(_LINE_WIDTH / 2, 0.0, 0.0), rgba=_BOUNDS_RGBA,
                points=points(6 * k, _BOX_POINTS)),
    ]
    for m, marker in enumerate(markers):
        marker["header"]["stamp"] = {"sec": i4[2 * m], "nanosec": i4[2 * m + 1]}
    markers[0]["id"], markers[1]["id"] = i4[6], i4[7]
    return {"markers": markers}
