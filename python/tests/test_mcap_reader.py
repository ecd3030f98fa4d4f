"""A trial log written by Rust (rhi_view::log) read with the official `mcap` Python reader.

The file comes from ``$RHI_SAMPLE_MCAP`` when set; otherwise the test writes it with
the Rust example ``write_sample_log PATH`` of rhi-sim (built by conftest.cargo_example,
respecting ``CARGO_TARGET_DIR``) and skips when cargo is not available. The expected counts are the contract
stated in ``crates/rhi-sim/examples/write_sample_log.rs``.
"""

from __future__ import annotations

import json
import os
import subprocess
from collections import defaultdict
from pathlib import Path

import pytest
from conftest import cargo_example

mcap_reader = pytest.importorskip("mcap.reader")
jsonschema = pytest.importorskip("jsonschema")

REPO = Path(__file__).resolve().parents[2]
STEPS = 20
SAMPLED_TOPICS = {
    "/joints/true": "rhi.Joints",
    "/joints/measured": "rhi.Joints",
    "/hand/own_px": "rhi.HandPixel",
    "/hand/fake_px": "rhi.HandPixel",
    "/skin/proximity": "rhi.SkinProximity",
    "/estimator/belief": "rhi.Belief",
    "/estimator/prior": "rhi.Prior",
    "/estimator/errors": "rhi.ErrorUnits",
    "/estimator/g_v": "rhi.VisualPrediction",
    "/estimator/g_t": "rhi.TouchLikelihood",
    "/estimator/free_energy": "rhi.FreeEnergy",
}
EVENT_TOPIC = "/touch/events"


@pytest.fixture(scope="module")
def sample_mcap(tmp_path_factory: pytest.TempPathFactory) -> Path:
    given = os.environ.get("RHI_SAMPLE_MCAP")
    if given:
        path = Path(given)
        if not path.is_file():
            pytest.fail(f"RHI_SAMPLE_MCAP={given} is not a file")
        return path
    path = tmp_path_factory.mktemp("mcap") / "sample.mcap"
    command = [str(cargo_example("write_sample_log")), str(path)]
    done = subprocess.run(command, cwd=REPO, capture_output=True, text=True, timeout=600)
    if done.returncode != 0:
        pytest.fail(f"{' '.join(command)} failed:\n{done.stderr}")
    return path


def read(path: Path):
    with path.open("rb") as f:
        reader = mcap_reader.make_reader(f)
        summary = reader.get_summary()
        messages = [
            (schema, channel, message, json.loads(message.data))
            for schema, channel, message in reader.iter_messages(log_time_order=False)
        ]
        metadata = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
    return summary, messages, metadata


def test_topics_counts_encodings_and_order(sample_mcap: Path) -> None:
    summary, messages, metadata = read(sample_mcap)
    assert summary is not None, "a finished file has a summary"
    assert summary.statistics.message_count == STEPS * len(SAMPLED_TOPICS) + 4

    by_topic: dict[str, list] = defaultdict(list)
    for schema, channel, message, decoded in messages:
        assert channel.message_encoding == "json"
        assert schema.encoding == "jsonschema"
        assert message.log_time == message.publish_time
        by_topic[channel.topic].append((schema.name, message.log_time, decoded))

    assert set(by_topic) == set(SAMPLED_TOPICS) | {EVENT_TOPIC}
    for topic, schema_name in SAMPLED_TOPICS.items():
        rows = by_topic[topic]
        assert len(rows) == STEPS, topic
        assert {name for name, _, _ in rows} == {schema_name}
        # Sampled at 20 Hz from t = 0: log time k * 50 ms, in order.
        assert [t for _, t, _ in rows] == [k * 50_000_000 for k in range(STEPS)], topic

    events = [decoded for _, _, decoded in by_topic[EVENT_TOPIC]]
    assert [e["kind"] for e in events] == ["visual_onset", "tactile_onset", "visual_end", "tactile_end"]
    assert [e["time_s"] for e in events] == pytest.approx([0.30, 0.35, 0.80, 0.85])

    skin = [decoded for _, _, decoded in by_topic["/skin/proximity"]]
    assert all(len(s["proximity"]) == 117 for s in skin)
    assert metadata["sample"] == {"steps": "20", "dt_s": "0.05"}


def test_every_message_validates_against_its_schema(sample_mcap: Path) -> None:
    _, messages, _ = read(sample_mcap)
    validators = {}
    for schema, channel, _, decoded in messages:
        if schema.id not in validators:
            document = json.loads(schema.data)
            jsonschema.Draft7Validator.check_schema(document)
            validators[schema.id] = jsonschema.Draft7Validator(document)
        errors = list(validators[schema.id].iter_errors(decoded))
        assert not errors, f"{channel.topic}: {[e.message for e in errors]}"
    # A broken message must fail, or the loop above proves nothing.
    joints = next(v for v in validators.values() if v.schema["title"] == "rhi.Joints")
    assert not joints.is_valid({"angles_rad": [0.1, None]})
    assert not joints.is_valid({"angles_rad": [0.1], "extra": 1})


def test_hand_pixels_are_normalised_by_the_image_width(sample_mcap: Path) -> None:
    _, messages, _ = read(sample_mcap)
    own = [d for _, c, _, d in messages if c.topic == "/hand/own_px"]
    assert all(h["visible"] for h in own), "the default camera sees the sample's hand"
    for h in own:
        assert h["normalised"] == pytest.approx([h["pixel_uv"][0] / 640, h["pixel_uv"][1] / 640])
        # Pixel noise of 1 px: the observation stays within 6 px of the true projection.
        assert abs(h["pixel_uv"][0] - h["true_pixel_uv"][0]) < 6
        assert abs(h["pixel_uv"][1] - h["true_pixel_uv"][1]) < 6
