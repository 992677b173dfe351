"""rosbag2-compatible MCAP bag writer, metadata.yaml and crash recovery (no rclpy needed).

A bag is a directory ``<dir>/`` holding ``<name>_0.mcap`` (``<name>`` is the directory's
basename) and, once the writer is closed, ``metadata.yaml``, laid out the way rosbag2 (Jazzy,
storage plugin ``mcap``) lays them out, so ``ros2 bag info``, Foxglove, ``mcap info``,
``rosbags`` and ``mcap_ros2.reader`` all open it.

The file follows rosbag2's conventions: MCAP profile ``ros2``, one schema per message type
with encoding ``ros2msg`` whose data is the *complete* message definition (the type's own
``.msg`` text, then for each nested type a line of 80 ``=``, ``MSG: pkg/Type`` and its text,
depth first, dependencies sorted, each type once), channels with message encoding ``cdr``
and metadata ``offered_qos_profiles`` (YAML) and ``topic_type_hash``, and a ``rosbag2``
metadata record carrying the same YAML as ``metadata.yaml``.

Crash behaviour. ``BagWriter`` closes the current chunk and flushes the file to the kernel at
least every ``flush_period`` seconds from a background thread (``fsync=True`` also pushes it
to the disk), so a SIGKILL loses at most about the last ``flush_period`` of data. Such a file
has no summary, footer or end magic and no ``metadata.yaml``; :func:`recover` reads its
records up to the break and rewrites it into a complete bag.

Example::

    with BagWriter('bags/demo', flush_period=1.0) as bag:
        bag.add_topic('/spacecraft/odom', 'nav_msgs/msg/Odometry', [qos_profile()])
        bag.write('/spacecraft/odom', time.time_ns(), cdr_bytes)
"""
from __future__ import annotations

import dataclasses
import importlib.util
import io
import json
import os
import re
import struct
import sys
import threading
import time
from pathlib import Path
from typing import Any, Dict, List, Mapping, Optional, Sequence, Union

import yaml
from mcap.exceptions import McapError
from mcap.records import Channel, Message, Metadata, Schema
from mcap.stream_reader import CRCValidationError, StreamReader
from mcap.writer import CompressionType, IndexType, Writer

__all__ = [
    'BagError', 'BagWriter', 'RecoverySummary', 'message_definition', 'qos_profile',
    'recover', 'recover_main', 'type_description_hash',
]

ROSBAG2_VERSION = 9          # rosbag2_bagfile_information version written by Jazzy
ROS_DISTRO = 'jazzy'
LIBRARY = 'spacecraft_sim.bag'
MCAP_MAGIC = b'\x89MCAP0\r\n'
SEPARATOR = '=' * 80
DEFAULT_CHUNK_SIZE = 256 * 1024
CUSTOM_DATA_RECORD = 'spacecraft_sim/custom_data'   # MCAP metadata record written at open
INFINITE_NS = 2**63 - 1      # rmw's "infinite" duration (9223372036 s 854775807 ns)

QosProfiles = Union[None, str, Sequence[Mapping[str, Any]]]


class BagError(Exception):
    """Raised for every problem writing, reading or recovering a bag."""


# --------------------------------------------------------------------------------------------
# Message definitions (what rosbag2's LocalMessageDefinitionSource produces)

_PRIMITIVES = {
    'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16', 'uint16',
    'int32', 'uint32', 'int64', 'uint64', 'string', 'wstring',
}
# Same expressions as rosbag2_cpp: first word of a line (optionally with [..]) before a space.
_MSG_FIELD_TYPE = re.compile(r'(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+')
_IDL_INCLUDE = re.compile(r'(?:^|\n)#include\s+(?:"|<)([a-zA-Z0-9_/]+)\.idl(?:"|>)')
_TYPE_NAME = re.compile(r'^([a-zA-Z][a-zA-Z0-9_]*)/(?:([a-zA-Z][a-zA-Z0-9_]*)/)?'
                        r'([a-zA-Z][a-zA-Z0-9_]*)$')


def _split_type(msgtype: str) -> tuple:
    match = _TYPE_NAME.match(msgtype)
    if not match:
        raise BagError(f'message type {msgtype!r} is not of the form pkg/msg/Type')
    return match.group(1), match.group(2) or 'msg', match.group(3)


def _share_dirs(package: str) -> List[Path]:
    """Candidate share/<package> directories: ament index first, then the interpreter's."""
    dirs: List[Path] = []
    try:
        from ament_index_python.packages import get_package_share_directory
        dirs.append(Path(get_package_share_directory(package)))
    except Exception:  # not importable, AMENT_PREFIX_PATH unset, or package not indexed
        pass
    for prefix in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep):
        if prefix:
            dirs.append(Path(prefix) / 'share' / package)
    dirs.append(Path(sys.prefix) / 'share' / package)
    try:  # the wheels put <prefix>/lib/pythonX.Y/site-packages/<pkg>/ next to <prefix>/share
        spec = importlib.util.find_spec(package)
    except (ImportError, ValueError):
        spec = None
    if spec is not None and spec.origin:
        dirs.append(Path(spec.origin).resolve().parents[4] / 'share' / package)
    unique = []
    for d in dirs:
        if d not in unique:
            unique.append(d)
    return unique


def _interface_file(package: str, namespace: str, name: str, ext: str) -> Optional[Path]:
    for share in _share_dirs(package):
        candidate = share / namespace / f'{name}{ext}'
        if candidate.is_file():
            return candidate
    return None


def message_definition(msgtype: str) -> tuple:
    """Complete definition of ``msgtype`` as rosbag2 stores it: ``(encoding, text)``.

    ``encoding`` is ``'ros2msg'`` (``.msg`` files found) or ``'ros2idl'`` (fallback to the
    ``.idl`` files, as rosbag2 does). Raises :class:`BagError` when neither is found.
    """
    try:
        return 'ros2msg', _full_text(msgtype, '.msg')
    except _NotFound:
        pass
    try:
        pkg, ns, name = _split_type(msgtype)
        return 'ros2idl', f'{SEPARATOR}\nIDL: {pkg}/{ns}/{name}\n' + _full_text(msgtype, '.idl')
    except _NotFound as err:
        raise BagError(f'no .msg or .idl definition found for {err} (searched share/ of the '
                       f'ament index, AMENT_PREFIX_PATH and {sys.prefix})') from None


class _NotFound(Exception):
    pass


def _full_text(root: str, ext: str) -> str:
    seen = set()
    cache: Dict[str, tuple] = {}

    def load(msgtype: str) -> tuple:
        if msgtype not in cache:
            pkg, ns, name = _split_type(msgtype)
            path = _interface_file(pkg, ns, name, ext)
            if path is None:
                raise _NotFound(msgtype)
            text = path.read_text(encoding='utf-8')
            if ext == '.msg':
                deps = set()
                for field_type in _MSG_FIELD_TYPE.findall(text):
                    if field_type in _PRIMITIVES:
                        continue
                    deps.add(field_type if '/' in field_type else f'{pkg}/{field_type}')
            else:
                deps = set(_IDL_INCLUDE.findall(text))
            cache[msgtype] = (text, sorted(deps))
        return cache[msgtype]

    def append(msgtype: str, depth: int) -> str:
        if depth <= 0:
            raise BagError(f'maximum recursion depth resolving the definition of {root}')
        text, deps = load(msgtype)
        parts = [text]
        for dep in deps:
            if dep not in seen:
                seen.add(dep)
                kind = 'MSG' if ext == '.msg' else 'IDL'
                parts.append(f'\n{SEPARATOR}\n{kind}: {dep}\n')
                parts.append(append(dep, depth - 1))
        return ''.join(parts)

    return append(root, 50)


def type_description_hash(msgtype: str) -> str:
    """RIHS01 type hash from the ``.json`` type description the wheels ship ('' if absent)."""
    try:
        pkg, ns, name = _split_type(msgtype)
    except BagError:
        return ''
    path = _interface_file(pkg, ns, name, '.json')
    if path is None:
        return ''
    try:
        hashes = json.loads(path.read_text(encoding='utf-8')).get('type_hashes', [])
    except (OSError, ValueError):
        return ''
    for entry in hashes:
        if entry.get('type_name') == f'{pkg}/{ns}/{name}':
            return str(entry.get('hash_string', ''))
    return ''


# --------------------------------------------------------------------------------------------
# QoS profiles (metadata.yaml version 9 spelling)

def _duration(ns: int) -> Dict[str, int]:
    ns = min(int(ns), INFINITE_NS)
    return {'sec': ns // 1_000_000_000, 'nsec': ns % 1_000_000_000}


def qos_profile(*, history: str = 'keep_last', depth: int = 10, reliability: str = 'reliable',
                durability: str = 'volatile', deadline_ns: int = INFINITE_NS,
                lifespan_ns: int = INFINITE_NS, liveliness: str = 'automatic',
                liveliness_lease_duration_ns: int = INFINITE_NS,
                avoid_ros_namespace_conventions: bool = False) -> Dict[str, Any]:
    """One offered QoS profile as rosbag2 (Jazzy, version 9) writes it."""
    return {
        'history': history,
        'depth': int(depth),
        'reliability': reliability,
        'durability': durability,
        'deadline': _duration(deadline_ns),
        'lifespan': _duration(lifespan_ns),
        'liveliness': liveliness,
        'liveliness_lease_duration': _duration(liveliness_lease_duration_ns),
        'avoid_ros_namespace_conventions': bool(avoid_ros_namespace_conventions),
    }


def _qos_list(profiles: QosProfiles) -> List[Dict[str, Any]]:
    if profiles is None or profiles == '':
        return []
    if isinstance(profiles, str):
        try:
            loaded = yaml.safe_load(profiles)
        except yaml.YAMLError as err:
            raise BagError(f'offered_qos_profiles is not valid YAML: {err}') from None
        if loaded is None:
            return []
        if not isinstance(loaded, list):
            raise BagError('offered_qos_profiles YAML must be a list of profiles')
        return [dict(x) for x in loaded]
    return [dict(x) for x in profiles]


def _qos_yaml(profiles: List[Dict[str, Any]]) -> str:
    if not profiles:
        return ''
    return yaml.safe_dump(profiles, sort_keys=False, default_flow_style=False).strip()


# --------------------------------------------------------------------------------------------
# metadata.yaml

@dataclasses.dataclass
class _Topic:
    name: str
    msgtype: str
    qos: List[Dict[str, Any]]
    type_hash: str
    channel_id: int = 0
    count: int = 0


def _metadata(file_name: str, topics: Sequence[_Topic], start_ns: Optional[int],
              end_ns: Optional[int], custom_data: Mapping[str, str]) -> Dict[str, Any]:
    count = sum(t.count for t in topics)
    start = int(start_ns) if count and start_ns is not None else 0
    duration = int(end_ns - start_ns) if count and end_ns is not None else 0
    return {'rosbag2_bagfile_information': {
        'version': ROSBAG2_VERSION,
        'storage_identifier': 'mcap',
        'duration': {'nanoseconds': duration},
        'starting_time': {'nanoseconds_since_epoch': start},
        'message_count': count,
        'topics_with_message_count': [{
            'topic_metadata': {
                'name': t.name,
                'type': t.msgtype,
                'serialization_format': 'cdr',
                'offered_qos_profiles': t.qos,
                'type_description_hash': t.type_hash,
            },
            'message_count': t.count,
        } for t in topics],
        'compression_format': '',
        'compression_mode': '',
        'relative_file_paths': [file_name],
        'files': [{
            'path': file_name,
            'starting_time': {'nanoseconds_since_epoch': start},
            'duration': {'nanoseconds': duration},
            'message_count': count,
        }],
        'custom_data': dict(custom_data),
        'ros_distro': ROS_DISTRO,
    }}


def _dump_yaml(data: Any) -> str:
    return yaml.safe_dump(data, sort_keys=False, default_flow_style=False)


def _write_text_atomic(path: Path, text: str) -> None:
    tmp = path.with_name(path.name + '.tmp')
    with open(tmp, 'w', encoding='utf-8') as fh:
        fh.write(text)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)


# --------------------------------------------------------------------------------------------
# Writer

class BagWriter:
    """Write a rosbag2 (MCAP storage) bag directory; use as a context manager.

    Args:
        path: bag directory to create; must not exist or be empty.
        chunk_size: close an MCAP chunk once it holds this many bytes (it is also closed at
            every flush). Values <= 0 disable chunking (every record goes straight to the file).
        flush_period: seconds; a background thread closes the open chunk and flushes the file at
            least this often, so a SIGKILL loses at most about this much data.
        fsync: also ``os.fsync`` at every flush (survives power loss, not just process death).
        custom_data: string key/values stored under ``custom_data`` in metadata.yaml.
    """

    def __init__(self, path: Union[str, os.PathLike], *, chunk_size: int = DEFAULT_CHUNK_SIZE,
                 flush_period: float = 1.0, fsync: bool = False,
                 custom_data: Optional[Mapping[str, str]] = None) -> None:
        if not isinstance(flush_period, (int, float)) or not flush_period > 0:
            raise BagError(f'flush_period must be a positive number of seconds, '
                           f'got {flush_period!r}')
        self.path = Path(path)
        self.name = self.path.resolve().name
        self.file_name = f'{self.name}_0.mcap'
        self.mcap_path = self.path / self.file_name
        self.metadata_path = self.path / 'metadata.yaml'
        self.chunk_size = int(chunk_size)
        self.flush_period = float(flush_period)
        self.fsync = bool(fsync)
        self.custom_data: Dict[str, str] = {}
        for key, value in (custom_data or {}).items():
            self.set_custom_data(key, value)
        self._topics: Dict[str, _Topic] = {}
        self._schemas: Dict[str, int] = {}
        self._start_ns: Optional[int] = None
        self._end_ns: Optional[int] = None
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread: Optional[threading.Thread] = None
        self._file: Optional[io.BufferedWriter] = None
        self._mcap: Optional[Writer] = None
        self._closed = False
        self.last_flush = 0.0          # time.monotonic() of the last flush
        self.flush_count = 0

    # context manager -----------------------------------------------------------------------
    def __enter__(self) -> 'BagWriter':
        self.open()
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        # Keep what was recorded even when the body failed: a complete file is worth more.
        self.close()

    # lifecycle -----------------------------------------------------------------------------
    def open(self) -> None:
        if self._mcap is not None or self._closed:
            raise BagError(f'bag {self.path} was already opened')
        if self.path.exists() and (not self.path.is_dir() or any(self.path.iterdir())):
            raise BagError(f'{self.path} exists already and is not an empty directory; '
                           f'not overwriting')
        try:
            self.path.mkdir(parents=True, exist_ok=True)
            self._file = open(self.mcap_path, 'wb')
        except OSError as err:
            raise BagError(f'cannot create bag {self.path}: {err}') from None
        self._mcap = Writer(
            self._file,
            chunk_size=max(self.chunk_size, 1),
            compression=CompressionType.NONE,
            index_types=IndexType.ALL,
            use_chunking=self.chunk_size > 0,
        )
        self._mcap.start(profile='ros2', library=LIBRARY)
        if self.custom_data:    # early copy, so that recover() can restore it after a crash
            self._mcap.add_metadata(CUSTOM_DATA_RECORD, dict(self.custom_data))
        self._flush_locked()
        self._thread = threading.Thread(target=self._flush_loop, name='bag-flush', daemon=True)
        self._thread.start()

    def close(self) -> None:
        """Finish the MCAP file (summary, footer) and write metadata.yaml. Idempotent."""
        if self._closed or self._mcap is None:
            self._closed = True
            return
        self._stop.set()
        if self._thread is not None and self._thread is not threading.current_thread():
            self._thread.join(timeout=5.0)
        with self._lock:
            self._closed = True
            meta = self._metadata()
            try:
                self._mcap.add_metadata('rosbag2', {
                    'serialized_metadata': _dump_yaml(meta['rosbag2_bagfile_information'])})
                self._mcap.finish()
                self._file.flush()
                os.fsync(self._file.fileno())
            finally:
                self._file.close()
            _write_text_atomic(self.metadata_path, _dump_yaml(meta))

    @property
    def closed(self) -> bool:
        return self._closed

    # topics and messages -------------------------------------------------------------------
    def set_custom_data(self, key: str, value: str) -> None:
        if not isinstance(key, str) or not isinstance(value, str):
            raise BagError(f'custom_data needs str keys and values, got {key!r}: {value!r}')
        self.custom_data[key] = value

    def add_topic(self, name: str, msgtype: str, offered_qos_profiles: QosProfiles = None, *,
                  msgdef: Optional[tuple] = None) -> int:
        """Declare a topic; returns its MCAP channel id.

        Args:
            name: topic name, e.g. ``/spacecraft/odom``.
            msgtype: ``pkg/msg/Type``.
            offered_qos_profiles: list of profile dicts (see :func:`qos_profile`) or the same as
                a YAML string; stored in the channel metadata and in metadata.yaml.
            msgdef: ``(encoding, text)`` to use instead of looking the definition up.
        """
        self._require_open()
        _split_type(msgtype)
        if msgtype.count('/') != 2:
            raise BagError(f'message type {msgtype!r} must be spelled pkg/msg/Type')
        if name in self._topics:
            known = self._topics[name]
            if known.msgtype != msgtype:
                raise BagError(f'topic {name} already added with type {known.msgtype}')
            return known.channel_id
        qos = _qos_list(offered_qos_profiles)
        topic = _Topic(name, msgtype, qos, type_description_hash(msgtype))
        encoding, text = msgdef if msgdef is not None else message_definition(msgtype)
        metadata = {'offered_qos_profiles': _qos_yaml(qos)}
        if topic.type_hash:
            metadata['topic_type_hash'] = topic.type_hash
        with self._lock:
            self._require_open()
            if msgtype not in self._schemas:
                self._schemas[msgtype] = self._mcap.register_schema(
                    name=msgtype, encoding=encoding, data=text.encode('utf-8'))
            topic.channel_id = self._mcap.register_channel(
                topic=name, message_encoding='cdr', schema_id=self._schemas[msgtype],
                metadata=metadata)
            self._topics[name] = topic
        return topic.channel_id

    def write(self, topic: str, timestamp_ns: int, data: Union[bytes, bytearray, memoryview],
              *, publish_time_ns: Optional[int] = None) -> None:
        """Append one CDR-serialised message received at ``timestamp_ns`` (ns since epoch)."""
        entry = self._topics.get(topic)
        if entry is None:
            raise BagError(f'topic {topic!r} was not added to the bag')
        timestamp_ns = int(timestamp_ns)
        if timestamp_ns < 0:
            raise BagError(f'negative timestamp {timestamp_ns}')
        with self._lock:
            self._require_open()
            self._mcap.add_message(
                channel_id=entry.channel_id, log_time=timestamp_ns, data=bytes(data),
                publish_time=timestamp_ns if publish_time_ns is None else int(publish_time_ns),
                sequence=entry.count & 0xFFFFFFFF)
            entry.count += 1
            if self._start_ns is None or timestamp_ns < self._start_ns:
                self._start_ns = timestamp_ns
            if self._end_ns is None or timestamp_ns > self._end_ns:
                self._end_ns = timestamp_ns

    def flush(self) -> None:
        """Close the open chunk and hand everything written so far to the kernel now."""
        with self._lock:
            self._require_open()
            self._flush_locked()

    # information ---------------------------------------------------------------------------
    @property
    def message_count(self) -> int:
        return sum(t.count for t in self._topics.values())

    def topic_counts(self) -> Dict[str, int]:
        return {t.name: t.count for t in self._topics.values()}

    # internals -----------------------------------------------------------------------------
    def _require_open(self) -> None:
        if self._mcap is None:
            raise BagError(f'bag {self.path} is not open (use it as a context manager)')
        if self._closed:
            raise BagError(f'bag {self.path} is closed')

    def _flush_locked(self) -> None:
        self._mcap.flush()          # closes the open chunk, writes it out, flushes the stream
        if self.fsync:
            os.fsync(self._file.fileno())
        self.last_flush = time.monotonic()
        self.flush_count += 1

    def _flush_loop(self) -> None:
        while not self._stop.wait(self.flush_period):
            with self._lock:
                if self._closed:
                    return
                try:
                    self._flush_locked()
                except (OSError, ValueError):  # disk full, file closed under us: keep going
                    pass

    def _metadata(self) -> Dict[str, Any]:
        return _metadata(self.file_name, list(self._topics.values()), self._start_ns,
                         self._end_ns, self.custom_data)


# --------------------------------------------------------------------------------------------
# Recovery

@dataclasses.dataclass
class RecoverySummary:
    """What :func:`recover` found and wrote."""

    bag: Path
    mcap: Path
    truncated: bool                 # the file had no valid end (crash) and was rewritten
    message_count: int
    topics: Dict[str, int]          # topic -> message count
    start_ns: int
    end_ns: int
    bytes_kept: int                 # bytes of the old file whose records were recovered
    bytes_dropped: int              # trailing bytes of an incomplete record, discarded
    backup: Optional[Path] = None   # the original truncated file, if kept
    metadata_written: bool = True   # False: intact file with its metadata.yaml, left alone

    @property
    def duration_s(self) -> float:
        return (self.end_ns - self.start_ns) / 1e9 if self.message_count else 0.0

    def line(self) -> str:
        what = 'recovered' if self.truncated else 'intact'
        text = (f'{what} {self.mcap}: {self.message_count} messages on {len(self.topics)} '
                f'topics over {self.duration_s:.3f} s')
        if self.truncated:
            text += f', dropped {self.bytes_dropped} trailing bytes'
        if not self.metadata_written:
            return text + f'; {self.bag / "metadata.yaml"} present, nothing changed'
        return text + f'; wrote {self.bag / "metadata.yaml"}'


def _find_mcap(bag_dir: Path) -> Path:
    if bag_dir.is_file():
        return bag_dir
    if not bag_dir.is_dir():
        raise BagError(f'{bag_dir} is neither a bag directory nor an .mcap file')
    preferred = bag_dir / f'{bag_dir.resolve().name}_0.mcap'
    if preferred.is_file():
        return preferred
    files = sorted(bag_dir.glob('*.mcap'))
    if len(files) != 1:
        raise BagError(f'expected one .mcap file in {bag_dir}, found {len(files)}')
    return files[0]


def _complete_records_end(data: bytes) -> tuple:
    """(end offset of the last complete record, whether the file ends with footer + magic)."""
    pos = len(MCAP_MAGIC)
    footer_seen = False
    while pos + 9 <= len(data):
        opcode = data[pos]
        length = int.from_bytes(data[pos + 1:pos + 9], 'little')
        end = pos + 9 + length
        if end > len(data):
            break
        pos = end
        if opcode == 0x02:      # Footer
            footer_seen = True
            break
    intact = footer_seen and data[pos:pos + len(MCAP_MAGIC)] == MCAP_MAGIC
    return pos, intact


def _read_records(data: bytes, end: int) -> tuple:
    """Schemas, channels, messages and metadata from data[8:end]; stops at the first bad one."""
    schemas: Dict[int, Schema] = {}
    channels: Dict[int, Channel] = {}
    messages: List[Message] = []
    metadata: List[Metadata] = []
    reader = StreamReader(io.BytesIO(data[len(MCAP_MAGIC):end]), skip_magic=True,
                          validate_crcs=True)
    try:
        for record in reader.records:
            if isinstance(record, Schema):
                schemas[record.id] = record
            elif isinstance(record, Channel):
                channels[record.id] = record
            elif isinstance(record, Message):
                messages.append(record)
            elif isinstance(record, Metadata):
                metadata.append(record)
    except (McapError, CRCValidationError, EOFError, struct.error, UnicodeDecodeError,
            ValueError):
        pass                    # EndOfFile at the break, or a damaged record: keep what we have
    return schemas, channels, messages, metadata


def recover(bag_dir: Union[str, os.PathLike], *, keep_original: bool = True) -> RecoverySummary:
    """Rebuild a readable bag from a truncated ``.mcap`` (e.g. after SIGKILL).

    Reads the records up to the break with mcap's stream reader (CRCs checked), ignoring the
    missing summary, footer and end magic, rewrites them into a complete MCAP file in place and
    writes ``metadata.yaml`` (custom_data written at open is restored, plus ``recovered_by``).
    With ``keep_original`` the truncated file is kept next to it as ``<file>.truncated``.
    An intact file is never rewritten: a missing metadata.yaml is written (from the copy the
    writer stored in the file at close when there is one). Raises :class:`BagError` when
    nothing readable is there.
    """
    bag = Path(bag_dir)
    mcap_path = _find_mcap(bag)
    if bag.is_file():
        bag = mcap_path.parent
    data = mcap_path.read_bytes()
    if len(data) < len(MCAP_MAGIC) or data[:len(MCAP_MAGIC)] != MCAP_MAGIC:
        raise BagError(f'{mcap_path} is empty or not an MCAP file ({len(data)} bytes); '
                       f'nothing to recover')
    end, intact = _complete_records_end(data)
    schemas, channels, messages, metadata_records = _read_records(data, end)
    bytes_dropped = 0 if intact else len(data) - end
    stored = {m.name: m.metadata for m in metadata_records}
    if intact and (bag / 'metadata.yaml').is_file():
        counts: Dict[str, int] = {}
        for msg in messages:
            topic = channels[msg.channel_id].topic if msg.channel_id in channels else '?'
            counts[topic] = counts.get(topic, 0) + 1
        times = [m.log_time for m in messages] or [0]
        return RecoverySummary(
            bag=bag, mcap=mcap_path, truncated=False, message_count=len(messages),
            topics=counts, start_ns=min(times), end_ns=max(times), bytes_kept=end,
            bytes_dropped=0, metadata_written=False)

    topics: Dict[int, _Topic] = {}
    for cid, channel in channels.items():
        schema = schemas.get(channel.schema_id)
        msgtype = schema.name if schema is not None else ''
        try:
            qos = _qos_list(channel.metadata.get('offered_qos_profiles', ''))
        except BagError:
            qos = []
        topics[cid] = _Topic(channel.topic, msgtype, qos,
                             channel.metadata.get('topic_type_hash', ''), cid)
    messages = [m for m in messages if m.channel_id in topics]
    messages.sort(key=lambda m: m.log_time)     # stable: keeps file order within a timestamp
    for msg in messages:
        topics[msg.channel_id].count += 1
    start_ns = messages[0].log_time if messages else 0
    end_ns = messages[-1].log_time if messages else 0
    file_name = mcap_path.name
    custom = dict(stored.get(CUSTOM_DATA_RECORD, {}))
    if not intact:
        custom['recovered_by'] = LIBRARY
    meta = _metadata(file_name, list(topics.values()), start_ns, end_ns, custom)
    serialized = stored.get('rosbag2', {}).get('serialized_metadata')
    if intact and serialized:     # the writer's own metadata, written at close
        try:
            meta = {'rosbag2_bagfile_information': yaml.safe_load(serialized)}
        except yaml.YAMLError:
            pass

    backup = None
    if not intact:
        tmp = mcap_path.with_name(mcap_path.name + '.recovering')
        with open(tmp, 'wb') as fh:
            writer = Writer(fh, compression=CompressionType.NONE, index_types=IndexType.ALL)
            writer.start(profile='ros2', library=LIBRARY + ' (recover)')
            schema_ids: Dict[int, int] = {}
            channel_ids: Dict[int, int] = {}
            for sid, schema in sorted(schemas.items()):
                schema_ids[sid] = writer.register_schema(schema.name, schema.encoding, schema.data)
            if custom:
                writer.add_metadata(CUSTOM_DATA_RECORD, custom)
            for cid, channel in sorted(channels.items()):
                channel_ids[cid] = writer.register_channel(
                    channel.topic, channel.message_encoding,
                    schema_ids.get(channel.schema_id, 0), dict(channel.metadata))
            for msg in messages:
                writer.add_message(channel_ids[msg.channel_id], msg.log_time, msg.data,
                                   msg.publish_time, msg.sequence)
            writer.add_metadata('rosbag2', {
                'serialized_metadata': _dump_yaml(meta['rosbag2_bagfile_information'])})
            writer.finish()
            fh.flush()
            os.fsync(fh.fileno())
        if keep_original:
            backup = mcap_path.with_name(mcap_path.name + '.truncated')
            os.replace(mcap_path, backup)
        os.replace(tmp, mcap_path)
    _write_text_atomic(bag / 'metadata.yaml', _dump_yaml(meta))
    return RecoverySummary(
        bag=bag, mcap=mcap_path, truncated=not intact, message_count=len(messages),
        topics={t.name: t.count for t in topics.values()}, start_ns=start_ns, end_ns=end_ns,
        bytes_kept=end, bytes_dropped=bytes_dropped, backup=backup)


def recover_main(argv: Optional[Sequence[str]] = None) -> int:
    """``recover BAG_DIR [...]``: repair bags after a crash; prints one line per bag.

    Exit code 0 when every bag is readable afterwards, 1 when one could not be recovered,
    2 on usage errors.
    """
    import argparse
    parser = argparse.ArgumentParser(
        prog='spacecraft_sim recover',
        description='Rebuild a readable rosbag2/MCAP bag (and its metadata.yaml) from a '
                    'recording cut short, e.g. by SIGKILL.')
    parser.add_argument('bags', nargs='+', metavar='BAG_DIR', help='bag directory or .mcap')
    parser.add_argument('--no-backup', action='store_true',
                        help='do not keep the truncated file as <file>.truncated')
    try:
        args = parser.parse_args(list(argv) if argv is not None else None)
    except SystemExit as err:
        return int(err.code or 0) if isinstance(err.code, int) else 2
    status = 0
    for bag in args.bags:
        try:
            summary = recover(bag, keep_original=not args.no_backup)
        except (BagError, OSError) as err:
            print(f'recover {bag}: error: {err}', file=sys.stderr)
            status = 1
            continue
        print(summary.line())
    return status


if __name__ == '__main__':
    sys.exit(recover_main())
