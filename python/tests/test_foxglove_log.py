"""A trial log's Foxglove topics read with the official tools and checked against the
simulation by independent computations.

The log is written by ``Lab.run_trial(mcap=...)`` (rhi_view::log through the Foxglove SDK);
it is read with the official ``mcap`` reader, and every ``/tf`` and ``/camera/*`` message
(and ``/scene`` when present) is decoded with Foxglove's published protobuf schemas
(``foxglove-schemas-protobuf``). The link poses are checked against forward kinematics
computed here from the URDF (xml.etree + numpy), the calibration against the camera's
configuration, and the camera's frame and intrinsics against the camera's own projection
of the hand (``/hand/own_px``).
"""

from __future__ import annotations

import json
import xml.etree.ElementTree as ET
from collections import defaultdict
from pathlib import Path

import numpy as np
import pytest

mcap_reader = pytest.importorskip("mcap.reader")
pytest.importorskip("google.protobuf")
FrameTransforms = pytest.importorskip("foxglove_schemas_protobuf.FrameTransforms_pb2").FrameTransforms
CameraCalibration = pytest.importorskip(
    "foxglove_schemas_protobuf.CameraCalibration_pb2"
).CameraCalibration
RawImage = pytest.importorskip("foxglove_schemas_protobuf.RawImage_pb2").RawImage
SceneUpdate = pytest.importorskip("foxglove_schemas_protobuf.SceneUpdate_pb2").SceneUpdate
rhi = pytest.importorskip("rhi")

REPO = Path(__file__).resolve().parents[2]
UR5 = REPO / "crates" / "rhi-sim" / "assets" / "ur5.urdf"
DECODERS = {
    "foxglove.FrameTransforms": FrameTransforms,
    "foxglove.CameraCalibration": CameraCalibration,
    "foxglove.RawImage": RawImage,
    "foxglove.SceneUpdate": SceneUpdate,
}
PROTOBUF_TOPICS = {
    "/tf": "foxglove.FrameTransforms",
    "/camera/calibration": "foxglove.CameraCalibration",
    "/camera/image": "foxglove.RawImage",
    "/scene": "foxglove.SceneUpdate",
}


@pytest.fixture(scope="module")
def trial_log(tmp_path_factory: pytest.TempPathFactory):
    """(by_topic, config) of one 12 s trial: topic → [(log_time_ns, schema, decoded)]."""
    path = tmp_path_factory.mktemp("foxglove") / "trial.mcap"
    lab = rhi.Lab()
    lab.run_trial(15.0, record=False, mcap=str(path))
    by_topic: dict[str, list] = defaultdict(list)
    with path.open("rb") as f:
        reader = mcap_reader.make_reader(f)
        for schema, channel, message in reader.iter_messages(log_time_order=True):
            if channel.message_encoding == "json":
                assert schema.encoding == "jsonschema"
                decoded = json.loads(message.data)
            else:
                assert channel.message_encoding == "protobuf", channel.topic
                assert schema.encoding == "protobuf", channel.topic
                assert PROTOBUF_TOPICS[channel.topic] == schema.name, channel.topic
                decoded = DECODERS[schema.name]()
                decoded.ParseFromString(message.data)
            by_topic[channel.topic].append((message.log_time, schema.name, decoded))
        metadata = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
    config = json.loads(metadata["rhi.trial"]["config"])
    return by_topic, config


# ---- forward kinematics from the URDF, independently of rhi ---------------------------


def rot_rpy(r: float, p: float, y: float) -> np.ndarray:
    """URDF rpy: fixed-axis roll, pitch, yaw, R = Rz(y) Ry(p) Rx(r)."""
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return rz @ ry @ rx


def rot_axis(axis: np.ndarray, angle: float) -> np.ndarray:
    """Rodrigues' formula."""
    k = axis / np.linalg.norm(axis)
    kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + np.sin(angle) * kx + (1 - np.cos(angle)) * kx @ kx


def homogeneous(rotation: np.ndarray, translation) -> np.ndarray:
    t = np.eye(4)
    t[:3, :3] = rotation
    t[:3, 3] = translation
    return t


def numbers(text, n=3):
    return [float(v) for v in text.split()] if text else [0.0] * n


class Urdf:
    def __init__(self, text: str) -> None:
        root = ET.fromstring(text)
        self.links = [link.get("name") for link in root.findall("link")]
        self.joints = []
        for joint in root.findall("joint"):
            origin = joint.find("origin")
            axis = joint.find("axis")
            self.joints.append(
                {
                    "name": joint.get("name"),
                    "type": joint.get("type"),
                    "parent": joint.find("parent").get("link"),
                    "child": joint.find("child").get("link"),
                    "xyz": numbers(origin.get("xyz") if origin is not None else None),
                    "rpy": numbers(origin.get("rpy") if origin is not None else None),
                    "axis": np.array(numbers(axis.get("xyz")) if axis is not None else [1.0, 0, 0]),
                }
            )
        children = {j["child"] for j in self.joints}
        roots = [link for link in self.links if link not in children]
        assert len(roots) == 1, roots
        self.root = roots[0]

    def movable_chain(self) -> list[str]:
        """Movable joints from the root outwards (the UR5 is a serial chain)."""
        depth = {self.root: 0}
        pending = list(self.joints)
        while pending:
            for j in list(pending):
                if j["parent"] in depth:
                    depth[j["child"]] = depth[j["parent"]] + 1
                    pending.remove(j)
        movable = [j for j in self.joints if j["type"] != "fixed"]
        return [j["name"] for j in sorted(movable, key=lambda j: depth[j["child"]])]

    def link_poses(self, angles: dict[str, float], world_from_root: np.ndarray) -> dict[str, np.ndarray]:
        poses = {self.root: world_from_root}
        pending = list(self.joints)
        while pending:
            for j in list(pending):
                if j["parent"] not in poses:
                    continue
                t = homogeneous(rot_rpy(*j["rpy"]), j["xyz"])
                q = angles.get(j["name"], 0.0)
                if j["type"] in ("revolute", "continuous"):
                    t = t @ homogeneous(rot_axis(j["axis"], q), [0, 0, 0])
                elif j["type"] == "prismatic":
                    t = t @ homogeneous(np.eye(3), j["axis"] / np.linalg.norm(j["axis"]) * q)
                poses[j["child"]] = poses[j["parent"]] @ t
                pending.remove(j)
        return poses


def quaternion_matrix(q) -> np.ndarray:
    x, y, z, w = q.x, q.y, q.z, q.w
    n = np.sqrt(x * x + y * y + z * z + w * w)
    x, y, z, w = x / n, y / n, z / n, w / n
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def composed(tf) -> dict[str, np.ndarray]:
    """World poses of every frame of one FrameTransforms message (a tree rooted at world)."""
    parent = {}
    for t in tf.transforms:
        assert t.child_frame_id not in parent, f"{t.child_frame_id} has two parents"
        parent[t.child_frame_id] = (
            t.parent_frame_id,
            homogeneous(quaternion_matrix(t.rotation), [t.translation.x, t.translation.y, t.translation.z]),
        )
    poses = {"world": np.eye(4)}

    def pose(frame: str) -> np.ndarray:
        if frame not in poses:
            up, t = parent[frame]
            poses[frame] = pose(up) @ t
        return poses[frame]

    for frame in parent:
        pose(frame)
    return poses


def world_from_base(arm: dict) -> np.ndarray:
    return homogeneous(rot_rpy(*arm["base_rpy_rad"]), arm["base_xyz_m"])


# ---- the tests ------------------------------------------------------------------------


def test_every_foxglove_message_decodes_with_the_published_schemas(trial_log) -> None:
    by_topic, _ = trial_log
    for topic in ("/tf", "/camera/calibration"):
        assert by_topic[topic], f"no {topic}"
    steps = len(by_topic["/joints/true"])
    assert steps == 240, "12 s at 20 Hz"
    assert len(by_topic["/tf"]) == steps
    assert len(by_topic["/camera/calibration"]) == 1
    assert [t for t, _, _ in by_topic["/tf"]] == [t for t, _, _ in by_topic["/joints/true"]]
    for topic in PROTOBUF_TOPICS:
        for _, name, decoded in by_topic.get(topic, []):
            assert decoded.ByteSize() > 0, topic


def test_link_frames_are_the_forward_kinematics_of_the_true_and_estimated_joints(trial_log) -> None:
    by_topic, config = trial_log
    urdf = Urdf(UR5.read_text())
    chain = urdf.movable_chain()
    arm = config["world"]["arm"]
    base = world_from_base(arm)
    estimated = [chain.index(name) for name in arm["estimated_joints"]]
    chain_q = {t: d["angles_rad"] for t, _, d in by_topic["/joints/chain"]}
    true_x = {t: d["angles_rad"] for t, _, d in by_topic["/joints/true"]}
    belief = {t: d["x_hat_rad"] for t, _, d in by_topic["/estimator/belief"]}
    worst = 0.0
    moved = 0.0
    for time, _, tf in by_topic["/tf"][::10]:
        poses = composed(tf)
        q_true = chain_q[time]
        assert [q_true[k] for k in estimated] == pytest.approx(true_x[time], abs=0)
        q_est = list(arm["fixed_pose_rad"])
        for k, v in zip(estimated, belief[time]):
            q_est[k] = v
        for prefix, q in (("", q_true), ("estimate/", q_est)):
            fk = urdf.link_poses(dict(zip(chain, q)), base)
            for link in urdf.links:
                logged = poses[prefix + link]
                worst = max(worst, float(np.abs(logged - fk[link]).max()))
        moved = max(moved, float(np.abs(np.array(q_est)[estimated] - np.array(q_true)[estimated]).max()))
    assert worst < 1e-9, f"largest difference from the URDF's forward kinematics {worst}"
    # The two arms differ (the belief starts off the truth), so the check tells them apart.
    assert moved > 0.05


def test_camera_calibration_is_the_configured_pinhole(trial_log) -> None:
    by_topic, config = trial_log
    camera = config["world"]["camera"]
    (_, _, cal), = by_topic["/camera/calibration"]
    assert (cal.width, cal.height) == (camera["width_px"], camera["height_px"])
    assert cal.frame_id == "camera"
    fx, fy = camera["fx_px"], camera["fy_px"]
    # ROS puts pixel centres at integers, rhi's camera at half-integers.
    cx, cy = camera["cx_px"] - 0.5, camera["cy_px"] - 0.5
    assert list(cal.K) == pytest.approx([fx, 0, cx, 0, fy, cy, 0, 0, 1], abs=1e-12)
    assert list(cal.P) == pytest.approx([fx, 0, cx, 0, 0, fy, cy, 0, 0, 0, 1, 0], abs=1e-12)
    assert list(cal.R) == pytest.approx(list(np.eye(3).ravel()), abs=0)
    assert cal.distortion_model == "plumb_bob" and not any(cal.D)


def test_the_camera_frame_and_calibration_project_the_hand_where_the_camera_does(trial_log) -> None:
    by_topic, _ = trial_log
    (_, _, cal), = by_topic["/camera/calibration"]
    k = np.array(cal.K).reshape(3, 3)
    own = {t: d for t, _, d in by_topic["/hand/own_px"]}
    checked = 0
    for time, _, tf in by_topic["/tf"][::20]:
        hand = own[time]
        if hand["true_pixel_uv"] is None:
            continue
        world_from_camera = composed(tf)["camera"]
        p = np.linalg.inv(world_from_camera) @ np.array([*hand["position_m"], 1.0])
        uv = (k @ p[:3])[:2] / p[2]
        # Back from ROS pixel centres to rhi's continuous pixel coordinates.
        assert uv + 0.5 == pytest.approx(hand["true_pixel_uv"], abs=1e-6)
        checked += 1
    assert checked >= 5


def test_the_robot_description_draws_every_collision_as_a_visual(trial_log) -> None:
    by_topic, _ = trial_log
    (time, schema, description), = by_topic["/robot_description"]
    assert time == 0 and schema == "std_msgs/String"
    logged = ET.fromstring(description["data"])
    original = ET.fromstring(UR5.read_text())
    assert [link.get("name") for link in logged.findall("link")] == [
        link.get("name") for link in original.findall("link")
    ]
    visuals = 0
    for link in logged.findall("link"):
        collisions = link.findall("collision")
        visuals_here = link.findall("visual")
        assert len(visuals_here) == len(collisions), link.get("name")
        for v, c in zip(visuals_here, collisions):
            shape = lambda e: [(g.tag, g.attrib) for g in e.find("geometry").iter()]  # noqa: E731
            assert shape(v) == shape(c)
            assert v.find("origin").attrib == c.find("origin").attrib
            assert v.find("material/color") is not None
        visuals += len(visuals_here)
    assert visuals == 7


def test_images_and_scenes_come_at_the_image_rate(trial_log) -> None:
    by_topic, _ = trial_log
    images = by_topic["/camera/image"]
    scenes = by_topic["/scene"]
    # 10 Hz of a 12 s trial sampled at 20 Hz: every other step from the first.
    tf_times = [t for t, _, _ in by_topic["/tf"]]
    assert [t for t, _, _ in images] == tf_times[::2]
    assert [t for t, _, _ in scenes] == tf_times[::2]
    for _, _, image in images[:3]:
        assert (image.encoding, image.width, image.height) == ("rgb8", 640, 480)
        assert image.step == 3 * 640 and len(image.data) == 3 * 640 * 480
        assert image.frame_id == "camera"


def orange(image) -> np.ndarray:
    """Pixels of the fake arm's colour (orange, render.rs's palette, any shading)."""
    a = np.frombuffer(image.data, np.uint8).reshape(image.height, image.width, 3).astype(int)
    r, g, b = a[..., 0], a[..., 1], a[..., 2]
    return (r > 1.3 * g) & (g > 1.5 * b) & (r > 40)


def test_the_fake_hand_is_drawn_where_the_camera_projects_it(trial_log) -> None:
    by_topic, _ = trial_log
    fake = {t: d for t, _, d in by_topic["/hand/fake_px"]}
    own = {t: d for t, _, d in by_topic["/hand/own_px"]}
    checked = 0
    for time, _, image in by_topic["/camera/image"][::10]:
        hand = fake[time]
        assert hand["true_pixel_uv"] is not None, "the default camera sees the fake hand"
        ys, xs = np.nonzero(orange(image))
        # Pixel centres at half-integers (rhi's camera convention).
        d = np.hypot(xs + 0.5 - hand["true_pixel_uv"][0], ys + 0.5 - hand["true_pixel_uv"][1])
        assert d.min() <= 2.0, f"t = {time * 1e-9} s: nearest fake-arm pixel {d.min():.2f} px away"
        # And the own hand, 15 cm away, is not drawn in the fake arm's colour.
        u, v = own[time]["true_pixel_uv"]
        assert np.hypot(xs + 0.5 - u, ys + 0.5 - v).min() > 5.0
        checked += 1
    assert checked >= 10


def test_the_scene_has_the_fake_arm_brushes_skin_and_seen_touch(trial_log) -> None:
    by_topic, _ = trial_log
    fake = {t: d for t, _, d in by_topic["/hand/fake_px"]}
    seen_any = 0
    for time, _, update in by_topic["/scene"]:
        entities = {e.id: e for e in update.entities}
        assert {"fake_arm", "real_brush", "seen_brush", "skin", "seen_touch"} <= set(entities)
        assert all(e.frame_id == "world" for e in update.entities)
        assert len(entities["skin"].spheres) == 117
        assert len(entities["fake_arm"].cylinders) >= 7
        touch = entities["seen_touch"].spheres
        if fake[time]["pixel_uv"] is not None:
            (sphere,) = touch
            p = sphere.pose.position
            assert [p.x, p.y, p.z] == pytest.approx(fake[time]["position_m"], abs=1e-12)
            seen_any += 1
        else:
            assert not touch
    assert seen_any > 0


@pytest.mark.parametrize("rate_hz, every", [(5.0, 4), (0.0, None)])
def test_the_image_rate_is_set_from_python(tmp_path, rate_hz, every) -> None:
    # 5 Hz of a 20 Hz trial: every fourth step from the first; 0: no images, no scene.
    path = tmp_path / "rate.mcap"
    rhi.run_trial(15.0, mcap=path, image_rate_hz=rate_hz)
    times: dict[str, list[int]] = defaultdict(list)
    with open(path, "rb") as f:
        for _, channel, message in mcap_reader.make_reader(f).iter_messages():
            times[channel.topic].append(message.log_time)
    if every is None:
        assert "/camera/image" not in times and "/scene" not in times
    else:
        assert times["/camera/image"] == times["/tf"][::every]
        assert times["/scene"] == times["/tf"][::every]


def test_a_negative_image_rate_is_a_config_error(tmp_path) -> None:
    with pytest.raises(rhi.ConfigError, match="image_rate_hz"):
        rhi.run_trial(15.0, mcap=tmp_path / "bad.mcap", image_rate_hz=-1.0)
