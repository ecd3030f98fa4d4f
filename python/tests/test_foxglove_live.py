"""The live view: `rhi trial --live` and `rhi.run_trial(..., live=True)` serve the Foxglove
WebSocket protocol (subprotocol ``foxglove.sdk.v1``), spoken here by the ``websockets``
client from the protocol's published description: the server advertises its channels
(JSON text messages), the client subscribes, and each message arrives as a binary frame
(opcode 1, subscription id u32 LE, log time u64 LE, payload), decoded with Foxglove's
published protobuf schemas. Ctrl-C (SIGINT) then stops the trial cleanly: the command
exits with 130 and the log it wrote is a finished MCAP file.
"""

from __future__ import annotations

import json
import os
import signal
import socket
import struct
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest
from conftest import rhi_binary

pytestmark = pytest.mark.skipif(os.name != "posix", reason="SIGINT delivery is POSIX-only")

ws_client = pytest.importorskip("websockets.sync.client")
mcap_reader = pytest.importorskip("mcap.reader")
FrameTransforms = pytest.importorskip("foxglove_schemas_protobuf.FrameTransforms_pb2").FrameTransforms
RawImage = pytest.importorskip("foxglove_schemas_protobuf.RawImage_pb2").RawImage

REPO = Path(__file__).resolve().parents[2]
SUBPROTOCOL = "foxglove.sdk.v1"


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def connect(port: int, child: subprocess.Popen, timeout_s: float = 600.0):
    """Connects once the server is up (after the world is simulated), failing early if
    the child exits first."""
    deadline = time.monotonic() + timeout_s
    while True:
        if child.poll() is not None:
            pytest.fail(f"the child exited with {child.returncode} before serving: {child.stderr.read()}")
        try:
            return ws_client.connect(
                f"ws://127.0.0.1:{port}", subprotocols=[SUBPROTOCOL], open_timeout=5, max_size=None
            )
        except (OSError, TimeoutError):
            if time.monotonic() > deadline:
                raise
            time.sleep(0.2)


def receive_live(port: int, child: subprocess.Popen, topics: list[str], count: int):
    """Subscribes to `topics` and returns {topic: [(log_time_ns, wall_s, decoded)]} with
    at least `count` messages of the first topic."""
    decoders = {"foxglove.FrameTransforms": FrameTransforms, "foxglove.RawImage": RawImage}
    with connect(port, child) as ws:
        assert ws.subprotocol == SUBPROTOCOL
        channels: dict[str, dict] = {}
        deadline = time.monotonic() + 60
        while not all(t in channels for t in topics):
            assert time.monotonic() < deadline, f"advertised {sorted(channels)}"
            frame = ws.recv(timeout=60)
            if isinstance(frame, str):
                op = json.loads(frame)
                if op["op"] == "advertise":
                    for c in op["channels"]:
                        channels[c["topic"]] = c
        for topic in topics:
            assert channels[topic]["encoding"] == "protobuf", topic
        subscriptions = {k + 1: topic for k, topic in enumerate(topics)}
        ws.send(
            json.dumps(
                {
                    "op": "subscribe",
                    "subscriptions": [
                        {"id": sid, "channelId": channels[topic]["id"]} for sid, topic in subscriptions.items()
                    ],
                }
            )
        )
        received: dict[str, list] = {topic: [] for topic in topics}
        while len(received[topics[0]]) < count:
            frame = ws.recv(timeout=60)
            if isinstance(frame, str):
                continue
            opcode, sid, log_time = struct.unpack_from("<BIQ", frame)
            if opcode != 1:
                continue
            topic = subscriptions[sid]
            decoded = decoders[channels[topic]["schemaName"]]()
            decoded.ParseFromString(frame[13:])
            received[topic].append((log_time, time.monotonic(), decoded))
        return received


def check_tf_stream(tf: list, speed: float) -> None:
    times = [t for t, _, _ in tf]
    assert times == sorted(times) and len(set(times)) == len(times)
    for _, _, message in tf:
        frames = {t.child_frame_id for t in message.transforms}
        assert {"base_link", "tool0", "estimate/base_link", "estimate/tool0", "camera"} <= frames
    # Paced: the messages cannot arrive faster than trial time at `speed` (a lower bound;
    # a loaded machine only makes them later).
    trial_s = (times[-1] - times[0]) * 1e-9
    wall_s = tf[-1][1] - tf[0][1]
    assert wall_s > 0.8 * trial_s / speed, (wall_s, trial_s)


def check_images(images: list) -> None:
    assert len(images) >= 5, "10 Hz images beside 20 Hz frames"
    for _, _, image in images:
        assert (image.encoding, image.width, image.height, image.step) == ("rgb8", 640, 480, 1920)
        assert len(image.data) == 640 * 480 * 3
        assert len(set(image.data[::997])) > 3, "a picture, not a blank"


def test_rhi_trial_live_serves_and_stops_cleanly_on_ctrl_c(tmp_path: Path) -> None:
    port = free_port()
    out = tmp_path / "live"
    child = subprocess.Popen(
        [str(rhi_binary()), "trial", "--live", "--port", str(port), "--speed", "2", "--out", str(out)],
        cwd=REPO,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        # A runner started with & has SIGINT ignored, and a child inherits that.
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    try:
        received = receive_live(port, child, ["/tf", "/camera/image"], count=30)
        check_tf_stream(received["/tf"], speed=2.0)
        check_images(received["/camera/image"])
        child.send_signal(signal.SIGINT)
        _, err = child.communicate(timeout=60)
    finally:
        if child.poll() is None:
            child.kill()
            child.wait()
    assert child.returncode == 130, err
    assert "interrupted; the log" in err, err
    assert "panicked" not in err, err
    with (out / "trial.mcap").open("rb") as f:
        reader = mcap_reader.make_reader(f)
        summary = reader.get_summary()
        assert summary is not None, "the interrupted log is finished"
        topics = {c.topic for c in summary.channels.values()}
    assert "/tf" in topics
    # Nothing listens on the port any more (SO_REUSEADDR: the closed connections' TIME_WAIT
    # does not count, a listening socket would).
    with socket.socket() as s:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        s.bind(("127.0.0.1", port))


def test_run_trial_live_from_python_stops_on_keyboard_interrupt(tmp_path: Path) -> None:
    port = free_port()
    log = tmp_path / "py-live.mcap"
    code = textwrap.dedent(
        f"""
        import rhi
        lab = rhi.Lab()
        print("started", flush=True)
        try:
            rhi.run_trial(15.0, lab=lab, mcap={str(log)!r}, live=True, port={port}, speed=1.0)
            print("finished", flush=True)
        except KeyboardInterrupt:
            print("interrupted", flush=True)
        """
    )
    child = subprocess.Popen(
        [sys.executable, "-c", code],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    try:
        assert child.stdout is not None
        assert child.stdout.readline().strip() == "started"
        received = receive_live(port, child, ["/tf", "/camera/image"], count=20)
        check_tf_stream(received["/tf"], speed=1.0)
        check_images(received["/camera/image"])
        child.send_signal(signal.SIGINT)
        out, err = child.communicate(timeout=60)
    finally:
        if child.poll() is None:
            child.kill()
            child.wait()
    assert "interrupted" in out.split(), (out, err)
    assert child.returncode == 0, err
    assert "PanicException" not in err
    with log.open("rb") as f:
        assert mcap_reader.make_reader(f).get_summary() is not None


def test_live_needs_a_log_and_a_sane_speed(tmp_path: Path) -> None:
    rhi = pytest.importorskip("rhi")
    lab = rhi.Lab({"trial": {"duration_s": 6.0}})
    with pytest.raises(rhi.ConfigError, match="mcap=PATH"):
        lab.run_trial(15.0, live=True)
    with pytest.raises(rhi.ConfigError, match="log.live.speed"):
        lab.run_trial(15.0, mcap=tmp_path / "t.mcap", live=True, speed=0.0)
    assert not (tmp_path / "t.mcap").exists()


def test_a_client_subscribing_after_the_start_gets_the_urdf_and_the_calibration(tmp_path: Path) -> None:
    """`/robot_description` and `/camera/calibration` are written once, at trial time 0,
    before any client can subscribe: the server sends the last of each to every client
    that subscribes later (latched), to that client only, so Foxglove draws the arm and
    the image. The URDF arrives as the JSON `{"data": <URDF>}` and names the UR5's links;
    the calibration decodes with Foxglove's schema and is 640 × 480."""
    CameraCalibration = pytest.importorskip(
        "foxglove_schemas_protobuf.CameraCalibration_pb2"
    ).CameraCalibration
    port = free_port()
    child = subprocess.Popen(
        [str(rhi_binary()), "trial", "--live", "--port", str(port), "--image-rate-hz", "0",
         "--out", str(tmp_path / "late")],
        cwd=REPO,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    try:
        with connect(port, child) as ws:
            wanted = ["/robot_description", "/camera/calibration"]
            channels: dict[str, dict] = {}
            while not all(t in channels for t in wanted):
                frame = ws.recv(timeout=60)
                if isinstance(frame, str):
                    op = json.loads(frame)
                    if op["op"] == "advertise":
                        for c in op["channels"]:
                            channels[c["topic"]] = c
            # Later than trial time 0 for certain: the trial is paced at real time.
            time.sleep(1.0)
            ws.send(json.dumps({"op": "subscribe", "subscriptions": [
                {"id": k + 1, "channelId": channels[t]["id"]} for k, t in enumerate(wanted)]}))
            got: dict[str, bytes] = {}
            deadline = time.monotonic() + 30
            while len(got) < 2:
                assert time.monotonic() < deadline, f"received only {sorted(got)}"
                frame = ws.recv(timeout=30)
                if isinstance(frame, str):
                    continue
                opcode, sid, _ = struct.unpack_from("<BIQ", frame)
                if opcode == 1:
                    got[wanted[sid - 1]] = frame[13:]
        urdf = json.loads(got["/robot_description"])["data"]
        assert "<robot" in urdf and "forearm_link" in urdf and "<visual" in urdf
        calibration = CameraCalibration()
        calibration.ParseFromString(got["/camera/calibration"])
        assert (calibration.width, calibration.height) == (640, 480)
        child.send_signal(signal.SIGINT)
        child.communicate(timeout=60)
    finally:
        if child.poll() is None:
            child.kill()
            child.wait()


class StalledClient:
    """A client of the live view that subscribes to every channel and then never reads:
    the WebSocket handshake and frames written by hand on a plain socket (RFC 6455: the
    server's frames unmasked, the client's masked), with a small receive buffer so that
    the server's writes to it block within a second. The ``websockets`` client cannot
    stall like this: it reads in a thread of its own."""

    def __init__(self, port: int, child: subprocess.Popen, timeout_s: float = 600.0) -> None:
        deadline = time.monotonic() + timeout_s
        while True:
            if child.poll() is not None:
                pytest.fail(f"the child exited with {child.returncode} before serving")
            sock = socket.socket()
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
            try:
                sock.connect(("127.0.0.1", port))
                break
            except OSError:
                sock.close()
                assert time.monotonic() < deadline, "the live view never came up"
                time.sleep(0.2)
        self.sock = sock
        sock.settimeout(30)
        key = "dGhlIHNhbXBsZSBub25jZQ=="
        sock.sendall(
            (
                f"GET / HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nUpgrade: websocket\r\n"
                f"Connection: Upgrade\r\nSec-WebSocket-Key: {key}\r\n"
                f"Sec-WebSocket-Version: 13\r\nSec-WebSocket-Protocol: {SUBPROTOCOL}\r\n\r\n"
            ).encode()
        )
        self.buffer = b""
        while b"\r\n\r\n" not in self.buffer:
            self.buffer += sock.recv(4096)
        head, self.buffer = self.buffer.split(b"\r\n\r\n", 1)
        assert head.startswith(b"HTTP/1.1 101"), head

    def _exactly(self, n: int) -> bytes:
        while len(self.buffer) < n:
            chunk = self.sock.recv(65536)
            assert chunk, "the server closed the connection during the handshake"
            self.buffer += chunk
        out, self.buffer = self.buffer[:n], self.buffer[n:]
        return out

    def frame(self) -> tuple[int, bytes]:
        first, second = self._exactly(2)
        length = second & 0x7F
        if length == 126:
            (length,) = struct.unpack(">H", self._exactly(2))
        elif length == 127:
            (length,) = struct.unpack(">Q", self._exactly(8))
        return first & 0x0F, self._exactly(length)

    def send_text(self, text: str) -> None:
        payload = text.encode()
        mask = os.urandom(4)
        header = bytes([0x81])
        n = len(payload)
        if n < 126:
            header += bytes([0x80 | n])
        elif n < 1 << 16:
            header += bytes([0x80 | 126]) + struct.pack(">H", n)
        else:
            header += bytes([0x80 | 127]) + struct.pack(">Q", n)
        masked = bytes(b ^ mask[i % 4] for i, b in enumerate(payload))
        self.sock.sendall(header + mask + masked)

    def subscribe_all_and_stall(self, topics: set[str]) -> None:
        channels: dict[str, int] = {}
        while not topics <= set(channels):
            opcode, payload = self.frame()
            if opcode == 1:
                op = json.loads(payload)
                if op["op"] == "advertise":
                    channels.update({c["topic"]: c["id"] for c in op["channels"]})
        self.send_text(json.dumps({"op": "subscribe", "subscriptions": [
            {"id": k + 1, "channelId": cid} for k, cid in enumerate(channels.values())]}))
        # From here on nothing is read.

    def close(self) -> None:
        self.sock.close()


def _live_child(port: int, out: Path, speed: float) -> subprocess.Popen:
    return subprocess.Popen(
        [str(rhi_binary()), "trial", "--live", "--port", str(port), "--speed", str(speed),
         "--out", str(out)],
        cwd=REPO,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )


def _assert_finished_log(path: Path) -> None:
    with path.open("rb") as f:
        assert mcap_reader.make_reader(f).get_summary() is not None, "the log is finished"


@pytest.mark.parametrize("stop", ["end", "ctrl-c"])
def test_a_client_that_never_reads_does_not_hold_up_the_trial(tmp_path: Path, stop: str) -> None:
    """A local client that subscribes to every channel (the 10 Hz camera images among them)
    and then never reads: the trial still ends on time, or on Ctrl-C within a fraction of
    a second, and its log is finished. The server queues at most LIVE_BACKLOG_MESSAGES
    (256) messages for the client, dropping the oldest, and closing waits at most
    LIVE_SHUTDOWN_TIMEOUT (0.1 s) for it before its connection is closed; before, both
    the end of the trial and Ctrl-C waited for ever."""
    port = free_port()
    out = tmp_path / "stalled"
    # 12 s of trial at 4× real time: 3 s of serving.
    child = _live_child(port, out, speed=4.0)
    client = None
    try:
        client = StalledClient(port, child)
        client.subscribe_all_and_stall({"/tf", "/camera/image"})
        if stop == "end":
            _, err = child.communicate(timeout=60)
            assert child.returncode == 0, err
        else:
            time.sleep(1.0)
            child.send_signal(signal.SIGINT)
            sent = time.monotonic()
            _, err = child.communicate(timeout=60)
            waited = time.monotonic() - sent
            assert child.returncode == 130, err
            # Measured 0.1-0.2 s on a loaded 2-core machine (the shutdown's 0.1 s wait
            # for the client, then the log's last chunk and summary); never, before.
            assert waited < 2.0, f"exited {waited:.2f} s after SIGINT"
        assert "panicked" not in err, err
    finally:
        if child.poll() is None:
            child.kill()
            child.wait()
        if client is not None:
            client.close()
    _assert_finished_log(out / "trial.mcap")
