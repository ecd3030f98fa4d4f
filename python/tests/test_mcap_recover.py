"""rhi.io reads logs cut short: every complete message, and says they were cut.

A complete log comes from ``rhi.run_trial(..., mcap=path)``; the expectations come from
the official ``mcap`` reader on the complete file (its summary's chunk indexes and
``make_reader``), never from rhi.io itself. The kill -9 test runs the ``rhi`` binary
(built by ``conftest.rhi_binary``; under ``CI=true`` a missing cargo
fails the test instead of skipping it).
"""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time
import warnings
from pathlib import Path
from typing import Dict, List, Tuple

import numpy as np
import pandas as pd
import pytest

# The official reader is the independent peer here (and rhi.io needs it): no skipping.
from conftest import rhi_binary

import mcap.reader as mcap_reader
from mcap.data_stream import ReadDataStream
from mcap.records import Chunk, Message
from mcap.stream_reader import breakup_chunk

import rhi
from rhi.io import TruncatedLogWarning

SHORT = {"trial": {"duration_s": 6.0}}
MAGIC_LEN = 8
OP_CHUNK, OP_DATA_END, OP_FOOTER = 0x06, 0x0F, 0x02

Row = Tuple[str, int, str]  # topic, log time ns, JSON text (canonical)


def normalize(value: object) -> object:
    """A JSON value as plain Python, every number a float and NaN as None: a DataFrame
    turns integer columns with nulls into floats and nulls into NaN."""
    if isinstance(value, dict):
        return {k: normalize(v) for k, v in value.items()}
    if isinstance(value, np.ndarray):
        return [normalize(v) for v in value.tolist()]
    if isinstance(value, (list, tuple)):
        return [normalize(v) for v in value]
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, float, np.integer, np.floating)):
        f = float(value)
        return None if math.isnan(f) else f
    return value


def canonical(value: object) -> str:
    """A message (bytes of JSON, or a decoded record) as canonical JSON text."""
    if isinstance(value, (bytes, bytearray, memoryview)):
        value = json.loads(bytes(value))
    return json.dumps(normalize(value), sort_keys=True)


@pytest.fixture(scope="module")
def complete_log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("recover") / "trial.mcap"
    rhi.run_trial(15, config=SHORT, seed=3, mcap=path)
    return path


def framing(data: bytes) -> List[Tuple[int, int, int]]:
    """(opcode, start, end) of every top-level record, by the MCAP framing (u8 opcode,
    u64 little-endian length)."""
    at, out = MAGIC_LEN, []
    while True:
        opcode = data[at]
        end = at + 9 + int.from_bytes(data[at + 1 : at + 9], "little")
        out.append((opcode, at, end))
        at = end
        if opcode == OP_FOOTER:
            assert at + MAGIC_LEN == len(data)
            return out


def official_chunks(path: Path) -> Tuple[List[Row], List[Tuple[int, List[Row]]]]:
    """The complete file by the official reader: all JSON messages in file order, and each
    chunk's end offset with its JSON messages (read through the summary's chunk indexes)."""
    with path.open("rb") as f:
        reader = mcap_reader.make_reader(f)
        summary = reader.get_summary()
        assert summary is not None
        # rhi.io tabulates the JSON topics (Foxglove's protobuf ones, /tf and /camera/*,
        # are left to foxglove-schemas-protobuf: test_foxglove_log.py).
        topics = {c.id: c.topic for c in summary.channels.values() if c.message_encoding == "json"}
        assert len(topics) < len(summary.channels), "the log has protobuf topics too"
        everything = [
            (channel.topic, message.log_time, canonical(message.data))
            for _, channel, message in reader.iter_messages(log_time_order=False)
            if channel.id in topics
        ]
        chunks = []
        for index in sorted(summary.chunk_indexes, key=lambda i: i.chunk_start_offset):
            f.seek(index.chunk_start_offset + 9)  # past the opcode and length
            chunk = Chunk.read(ReadDataStream(f))
            rows = [
                (topics[r.channel_id], r.log_time, canonical(r.data))
                for r in breakup_chunk(chunk)
                if isinstance(r, Message) and r.channel_id in topics
            ]
            chunks.append((index.chunk_start_offset + index.chunk_length, rows))
    return everything, chunks


def recovered_rows(frames: Dict[str, pd.DataFrame], order: List[Row]) -> List[Row]:
    """The messages of rhi.io's DataFrames, in the file order of ``order``."""
    rows = []
    for topic, frame in frames.items():
        for record in frame.to_dict("records"):
            t = round(record.pop("log_time_s") * 1e9)
            rows.append((topic, t, canonical(record)))
    position = {row[:2]: i for i, row in enumerate(order)}
    return sorted(rows, key=lambda r: position[r[:2]])


def test_a_complete_log_reads_like_the_official_reader_and_is_not_marked(complete_log: Path) -> None:
    everything, _ = official_chunks(complete_log)
    with warnings.catch_warnings():
        warnings.simplefilter("error", TruncatedLogWarning)
        frames = rhi.io.read_trial_log(complete_log)
        meta = rhi.io.read_trial_metadata(complete_log)
    assert recovered_rows(frames, everything) == everything
    assert all(f.attrs["truncated"] is False and f.attrs["unreadable_bytes"] == 0 for f in frames.values())
    assert meta["seed"] == "3"


def test_a_log_cut_anywhere_reads_every_message_of_its_complete_chunks(complete_log: Path, tmp_path: Path) -> None:
    data = complete_log.read_bytes()
    records = framing(data)
    everything, chunks = official_chunks(complete_log)
    chunk_records = [r for r in records if r[0] == OP_CHUNK]
    assert len(chunk_records) == len(chunks) >= 3
    data_end = next(r for r in records if r[0] == OP_DATA_END)
    footer = next(r for r in records if r[0] == OP_FOOTER)
    cuts = {
        "mid-first-chunk": (chunk_records[0][1] + chunk_records[0][2]) // 2,
        "mid-last-chunk": (chunk_records[-1][1] + chunk_records[-1][2]) // 2,
        "last-byte-of-a-chunk": chunk_records[1][2] - 1,
        "right-after-a-chunk": chunk_records[1][2],
        "after-the-last-chunk": data_end[1],
        "in-the-summary": (data_end[2] + footer[1]) // 2,
        "before-the-footer": footer[1],
        "in-the-end-magic": len(data) - 3,
    }
    for name, cut in cuts.items():
        path = tmp_path / f"{name}.mcap"
        path.write_bytes(data[:cut])
        with pytest.warns(TruncatedLogWarning, match=r"stops before its footer") as caught:
            frames = rhi.io.read_trial_log(path)
        readable = max([end for _, _, end in records if end <= cut] + [MAGIC_LEN])
        assert f"{cut - readable} bytes after them unreadable" in str(caught[0].message), name
        expected = [row for end, rows in chunks if end <= cut for row in rows]
        got = recovered_rows(frames, everything)
        assert got == expected, name
        assert got == everything[: len(got)], f"{name}: a prefix of the complete log"
        for frame in frames.values():
            assert frame.attrs["truncated"] is True, name
            assert frame.attrs["unreadable_bytes"] == cut - readable, name
            assert frame.attrs["source"] == str(path)
        with pytest.warns(TruncatedLogWarning):
            meta = rhi.io.read_trial_metadata(path)
        assert meta["seed"] == "3" and meta["distance_cm"] == "15"


def test_garbage_and_corrupt_files_raise_log_error(complete_log: Path, tmp_path: Path) -> None:
    for name, content in {
        "empty": b"",
        "text": b"distance_cm,drift_cm\n15,0.3\n",
        "short-magic": b"\x89MCA",
        "zeros": bytes(4096),
    }.items():
        path = tmp_path / f"{name}.mcap"
        path.write_bytes(content)
        with pytest.raises(rhi.LogError, match="not an MCAP file") as info:
            rhi.io.read_trial_log(path)
        assert str(path) in str(info.value)
        with pytest.raises(rhi.LogError):
            rhi.io.read_trial_metadata(path)
    # A byte flipped inside a compressed chunk: corruption, not truncation.
    data = bytearray(complete_log.read_bytes())
    _, _, end = next(r for r in framing(bytes(data)) if r[0] == OP_CHUNK)
    data[end - 20] ^= 0xFF
    path = tmp_path / "flipped.mcap"
    path.write_bytes(bytes(data))
    with pytest.raises(rhi.LogError, match="corrupt MCAP") as info:
        rhi.io.read_trial_log(path)
    assert isinstance(info.value, OSError) and str(path) in str(info.value)


def test_a_missing_log_with_a_writer_temporary_names_it_and_recovers_on_request(
    complete_log: Path, tmp_path: Path
) -> None:
    data = complete_log.read_bytes()
    chunk = next(r for r in framing(data) if r[0] == OP_CHUNK)
    final = tmp_path / "trial.mcap"
    temporary = tmp_path / ".trial.mcap.tmp-4242-0"
    temporary.write_bytes(data[: chunk[2] + 5])
    with pytest.raises(rhi.LogError, match="recover=True") as info:
        rhi.io.read_trial_log(final)
    assert str(temporary) in str(info.value) and str(final) in str(info.value)
    with pytest.warns(TruncatedLogWarning, match="never finished"):
        frames = rhi.io.read_trial_log(final, recover=True)
    assert all(f.attrs["source"] == str(temporary) and f.attrs["truncated"] for f in frames.values())
    assert sum(len(f) for f in frames.values()) > 0
    with pytest.raises(FileNotFoundError):
        rhi.io.read_trial_log(tmp_path / "other.mcap", recover=True)


@pytest.mark.skipif(sys.platform == "win32", reason="SIGKILL is POSIX")
def test_rhi_trial_killed_with_sigkill_leaves_a_recoverable_temporary(tmp_path: Path) -> None:
    binary = rhi_binary()
    config = tmp_path / "long.toml"
    config.write_text("[trial]\nduration_s = 600.0\n")
    out = tmp_path / "out"
    process = subprocess.Popen(
        [str(binary), "trial", "--config", str(config), "--out", str(out)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
    )
    final = out / "trial.mcap"
    try:
        # Learning g_v comes first; then the log's temporary grows, flushed every 1 s of
        # trial time. Wait for more than the 5 s settle phase to be flushed: with the
        # rendered images at 10 Hz the log grows by about 125 kB per second of trial.
        deadline = time.monotonic() + 900
        temporary = None
        while time.monotonic() < deadline:
            assert process.poll() is None, process.stderr.read().decode() if process.stderr else ""
            found = rhi.io.writer_temporaries(final)
            if found and found[0].stat().st_size > 1_000_000:
                temporary = found[0]
                break
            time.sleep(0.2)
        assert temporary is not None, "the trial's log did not grow in time"
    finally:
        process.send_signal(signal.SIGKILL)
        process.wait(timeout=60)
    assert process.returncode == -signal.SIGKILL
    assert not final.exists(), "no half-written final file"
    assert rhi.io.writer_temporaries(final) == [temporary]
    assert temporary.name.startswith(f".trial.mcap.tmp-{process.pid}-")

    with pytest.raises(rhi.LogError, match="recover=True"):
        rhi.io.read_trial_log(final)
    with pytest.warns(TruncatedLogWarning):
        frames = rhi.io.read_trial_log(final, recover=True)
    with pytest.warns(TruncatedLogWarning):
        meta = rhi.io.read_trial_metadata(final, recover=True)
    assert json.loads(meta["config"])["trial"]["duration_s"] == 600.0
    belief = frames["/estimator/belief"]
    assert belief.attrs["truncated"] is True and len(belief) > 100

    # The same trial, finished, read by the official reader: the recovered messages are
    # exactly its first ones (the settle phase and on do not depend on the duration).
    reference = tmp_path / "reference.mcap"
    rhi.run_trial(15, config={"trial": {"duration_s": 12.0}}, seed=int(meta["seed"]), mcap=reference)
    with reference.open("rb") as f:
        official: Dict[str, List[Tuple[int, str]]] = {}
        for _, channel, message in mcap_reader.make_reader(f).iter_messages(log_time_order=False):
            if channel.message_encoding != "json":
                continue  # /tf, /camera/*: not tabulated by rhi.io
            official.setdefault(channel.topic, []).append((message.log_time, canonical(message.data)))
    compared = 0
    for topic, frame in frames.items():
        ours = [
            (round(r.pop("log_time_s") * 1e9), canonical(r)) for r in frame.to_dict("records")
        ]
        n = min(len(ours), len(official[topic]), 100)  # the 5 s settle phase at 20 Hz
        if topic == "/robot_description":
            assert n == 1, "written once, at time 0"
        elif topic != "/touch/events":
            assert n == 100, topic
        assert ours[:n] == official[topic][:n], topic
        compared += n
    assert compared >= 100 * 10
