"""rosbag2-compatible MCAP bag writer (no rclpy needed); message definitions are in
``msgdefs.py``, the ``metadata.yaml`` layout in ``metadata.py``, crash recovery in
``recover.py``.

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

import io
import os
import threading
import time
from pathlib import Path
from typing import Any, Dict, Mapping, Optional, Union

from mcap.writer import CompressionType, IndexType, Writer

from spacecraft_sim.bag.errors import BagError
from spacecraft_sim.bag.metadata import (CUSTOM_DATA_RECORD, DEFAULT_CHUNK_SIZE, LIBRARY, QosProfiles, Topic,
                                         bagfile_metadata, dump_yaml, qos_list, qos_yaml,
                                         write_text_atomic)
from spacecraft_sim.bag.msgdefs import _split_type, message_definition, type_description_hash

__all__ = ['BagWriter']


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
        self._topics: Dict[str, Topic] = {}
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
                    'serialized_metadata': dump_yaml(meta['rosbag2_bagfile_information'])})
                self._mcap.finish()
                self._file.flush()
                os.fsync(self._file.fileno())
            finally:
                self._file.close()
            write_text_atomic(self.metadata_path, dump_yaml(meta))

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
        qos = qos_list(offered_qos_profiles)
        topic = Topic(name, msgtype, qos, type_description_hash(msgtype))
        encoding, text = msgdef if msgdef is not None else message_definition(msgtype)
        metadata = {'offered_qos_profiles': qos_yaml(qos)}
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
        return bagfile_metadata(self.file_name, list(self._topics.values()), self._start_ns,
                         self._end_ns, self.custom_data)


