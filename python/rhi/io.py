"""Reading what rhi writes: the MCAP trial log (``rhi.run_trial(..., mcap=path)``,
``rhi trial``) and the trial tables (``trials.csv`` of ``rhi replicate`` and
``python -m rhi report``).

The log holds one JSON message per topic and step (topics and schemas:
``rhi_view::log::topics``); reading needs the ``mcap`` package (the test extra).

Logs cut short
--------------
rhi writes a log to a temporary ``.NAME.tmp-<pid>-<n>`` beside its path and renames it
into place when the trial ends, so a log at its path is complete. A writer killed
outright (SIGKILL, power loss) leaves only its temporary, which ends without its summary
and footer, maybe in the middle of a record. The readers here read any such file front
to back with the official ``mcap`` package's :class:`mcap.stream_reader.StreamReader`
(the summary-based ``make_reader`` cannot open it), keep every whole record (a chunk cut
in the middle is dropped whole, with the messages in it) and then:

- warn with a :class:`TruncatedLogWarning` naming the file and the unreadable bytes;
- mark each DataFrame of :func:`read_trial_log`: ``df.attrs["truncated"]`` (``True``
  or ``False``), ``df.attrs["unreadable_bytes"]`` (bytes after the last complete
  record) and ``df.attrs["source"]`` (the file read).

When the log's path does not exist but a writer's temporary of it does, they raise
:class:`rhi.LogError` naming the temporary, or with ``recover=True`` read the newest
temporary instead (with the warning). A file that is not MCAP, or is corrupt other than
by being cut short (bad magic, a bad CRC, a chunk that does not decompress), raises
:class:`rhi.LogError` naming it.
"""

from __future__ import annotations

import io
import json
import os
import warnings
from collections import defaultdict
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Dict, List, Optional, Tuple, Union

import pandas as pd

from ._rhi import LogError

__all__ = [
    "TruncatedLogWarning",
    "read_trial_log",
    "read_trial_metadata",
    "read_trial_table",
    "writer_temporaries",
]

PathLike = Union[str, "os.PathLike[str]"]

_TEMPORARY_MARKER = ".tmp-"


class TruncatedLogWarning(UserWarning):
    """An MCAP log was read from a file that stops before its footer (its writer was
    killed, or is still writing): only the messages of its complete records were read.
    The DataFrames of :func:`read_trial_log` carry ``attrs["truncated"] = True``."""


@dataclass
class _Scan:
    """Everything one pass over a log file found."""

    source: str
    file_bytes: int
    readable_bytes: int = 0
    truncated: bool = False
    #: (topic, log time ns, decoded JSON) in file order.
    messages: List[Tuple[str, int, Any]] = field(default_factory=list)
    #: (name, entries) in file order.
    metadata: List[Tuple[str, Dict[str, str]]] = field(default_factory=list)

    @property
    def unreadable_bytes(self) -> int:
        return self.file_bytes - self.readable_bytes


def writer_temporaries(path: PathLike) -> List[Path]:
    """The temporaries ``.NAME.tmp-*`` that writers of the log ``path`` left beside it (a
    writer killed before it finished, or one still writing), newest first."""
    path = Path(os.fspath(path))
    folder = path.parent
    prefix = f".{path.name}{_TEMPORARY_MARKER}"
    try:
        found = [p for p in folder.iterdir() if p.name.startswith(prefix)]
    except FileNotFoundError:
        return []

    def modified(p: Path) -> float:
        try:
            return p.stat().st_mtime
        except FileNotFoundError:  # renamed into place meanwhile
            return 0.0

    return sorted(found, key=modified, reverse=True)


def _resolve(path: PathLike, recover: bool) -> Tuple[str, Optional[str]]:
    """The file to read for the log ``path``, and a note when it is a writer's temporary."""
    given = os.fspath(path)
    if os.path.exists(given):
        return given, None
    leftovers = writer_temporaries(given)
    if not leftovers:
        raise FileNotFoundError(2, "no such trial log", given)
    if not recover:
        raise LogError(
            f"{given}: no such file, but its writer's unfinished temporary {leftovers[0]} "
            "exists (the writer was killed or is still writing); read it with "
            "read_trial_log(path, recover=True) (or pass the temporary's path) to recover "
            "its complete messages"
        )
    return os.fspath(leftovers[0]), f"the log {given} was never finished: read its writer's temporary"


_MAGIC = b"\x89MCAP0\r\n"
_OP_FOOTER = 0x02


def _whole_records(data: bytes) -> Tuple[int, bool]:
    """The end of the last whole top-level record of the MCAP bytes ``data`` (after the
    start magic; each record is an opcode byte, a little-endian u64 length and that many
    bytes), and whether the file is complete (a footer followed by the end magic)."""
    at = len(_MAGIC)
    while at + 9 <= len(data):
        end = at + 9 + int.from_bytes(data[at + 1 : at + 9], "little")
        if end > len(data):
            break
        opcode, at = data[at], end
        if opcode == _OP_FOOTER:
            return at, data[at:] == _MAGIC
    return at, False


def _scan(source: str, *, messages: bool = True) -> _Scan:
    """Reads every whole record of the MCAP file ``source`` front to back (decoding the
    messages only when ``messages``)."""
    try:
        from mcap.exceptions import EndOfFile
        from mcap.records import Channel, DataEnd, Message, Metadata
        from mcap.stream_reader import StreamReader
    except ImportError as e:  # pragma: no cover - depends on the environment
        raise ImportError("reading MCAP logs needs the `mcap` package (pip install mcap)") from e

    with open(source, "rb") as f:
        data = f.read()
    if not data.startswith(_MAGIC):
        raise LogError(f"{source}: not an MCAP file (it does not start with the MCAP magic)")
    # The official StreamReader takes a short read at the end of a file for a whole
    # record, so it is given only the whole records: then it ends cleanly.
    readable, complete = _whole_records(data)
    scan = _Scan(source=source, file_bytes=len(data), truncated=not complete)
    scan.readable_bytes = len(data) if complete else readable
    channels: Dict[int, Tuple[str, str]] = {}
    in_summary = False
    reader = StreamReader(io.BytesIO(data if complete else data[:readable]), validate_crcs=True)
    records = iter(reader.records)
    while True:
        try:
            record = next(records)
        except StopIteration:
            break
        except EndOfFile:
            if complete:  # pragma: no cover - the framing said every record is whole
                raise LogError(f"{source}: corrupt MCAP: a record ends past the end of the file") from None
            break
        except Exception as e:  # noqa: BLE001 - McapError, CRC errors, and the
            # decompressors' own types (zstandard.ZstdError derives from Exception only)
            raise LogError(f"{source}: corrupt MCAP: {e!r}") from None
        if isinstance(record, DataEnd):
            in_summary = True
        elif isinstance(record, Channel):
            channels[record.id] = (record.topic, record.message_encoding)
        elif isinstance(record, Message) and messages and not in_summary:
            known = channels.get(record.channel_id)
            if known is None:
                raise LogError(f"{source}: a message on unknown channel {record.channel_id}")
            topic, encoding = known
            if encoding != "json":
                # Foxglove's schemas (protobuf: /tf, /scene, /camera/*): not tabular.
                continue
            try:
                decoded = json.loads(record.data)
            except ValueError as e:
                raise LogError(f"{source}: {topic}: a message that is not JSON ({e})") from None
            scan.messages.append((topic, record.log_time, decoded))
        elif isinstance(record, Metadata) and not in_summary:
            scan.metadata.append((record.name, dict(record.metadata)))
    return scan


def _read(path: PathLike, recover: bool, *, messages: bool = True) -> _Scan:
    source, note = _resolve(path, recover)
    scan = _scan(source, messages=messages)
    if scan.truncated or note is not None:
        what = f"{note} {source}" if note is not None else source
        if scan.truncated:
            how = (
                f"the file stops before its footer; read the messages of its first "
                f"{scan.readable_bytes} bytes, {scan.unreadable_bytes} bytes after them unreadable"
            )
        else:
            how = "it is complete"
        warnings.warn(TruncatedLogWarning(f"{what}: {how}"), stacklevel=3)
    return scan


def read_trial_log(path: PathLike, *, recover: bool = False) -> Dict[str, pd.DataFrame]:
    """Every JSON topic of an MCAP trial log as a DataFrame: one row per message in
    log-time order, a ``log_time_s`` column and one column per field of the JSON message
    (vector fields hold lists). The topics in Foxglove's protobuf schemas (``/tf``,
    ``/scene``, ``/camera/image``, ``/camera/calibration``) are left out: decode them with
    the ``foxglove-schemas-protobuf`` package.

    Parameters
    ----------
    path : str or os.PathLike
        The log, e.g. ``results/trial.mcap``.
    recover : bool, default False
        When ``path`` does not exist, read the newest temporary its writer left beside it
        (see :func:`writer_temporaries`) instead of raising :class:`rhi.LogError`.

    Returns
    -------
    dict of str to pandas.DataFrame
        Topic → messages. ``attrs["truncated"]`` says whether the file stopped before its
        footer, ``attrs["unreadable_bytes"]`` how many bytes after its last complete record
        were lost, ``attrs["source"]`` which file was read.

    Warns
    -----
    TruncatedLogWarning
        When the file stops before its footer, or a temporary was read.

    Raises
    ------
    rhi.LogError
        When the file is not MCAP or is corrupt, or when only a writer's temporary exists
        and ``recover`` is false.
    FileNotFoundError
        When neither the file nor a temporary of it exists.
    """
    scan = _read(path, recover)
    rows: Dict[str, List[Dict[str, Any]]] = defaultdict(list)
    for topic, log_time, decoded in scan.messages:
        record: Dict[str, Any] = {"log_time_s": log_time * 1e-9}
        if isinstance(decoded, dict):
            record.update(decoded)
        else:
            record["value"] = decoded
        rows[topic].append(record)
    frames = {}
    for topic, records in rows.items():
        frame = pd.DataFrame(records)
        frame = frame.sort_values("log_time_s", kind="stable", ignore_index=True)
        frame.attrs["truncated"] = scan.truncated
        frame.attrs["unreadable_bytes"] = scan.unreadable_bytes
        frame.attrs["source"] = scan.source
        frames[topic] = frame
    return frames


def read_trial_metadata(path: PathLike, name: str = "rhi.trial", *, recover: bool = False) -> Dict[str, str]:
    """The metadata record ``name`` of an MCAP trial log (distance_cm, side, modality,
    synchrony, variant, seed and the whole configuration as JSON in "config").

    Reads truncated files and writers' temporaries as :func:`read_trial_log` does (with
    its ``recover`` and its :class:`TruncatedLogWarning`); raises ``KeyError`` when the
    record is not in the file (or not in its readable part)."""
    scan = _read(path, recover, messages=False)
    for record_name, entries in scan.metadata:
        if record_name == name:
            return entries
    raise KeyError(f"{scan.source}: no metadata record {name!r}")


def read_trial_table(path: PathLike) -> pd.DataFrame:
    """A trial table written as CSV (the columns of :func:`rhi.trial_table`)."""
    return pd.read_csv(os.fspath(path))
