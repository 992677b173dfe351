"""Crash recovery of bags written by :class:`spacecraft_sim.bag.BagWriter`.

After a SIGKILL the MCAP file has no summary, footer or end magic and there is no
``metadata.yaml``; :func:`recover` reads its records up to the break (checking each record's
length itself: mcap's stream reader returns short reads silently), rewrites a valid file in
place (the damaged original kept as ``<file>.truncated``) and writes ``metadata.yaml``.
``python -m spacecraft_sim recover bags/<run>/`` calls :func:`recover_main`.
"""
from __future__ import annotations

import dataclasses
import io
import os
import struct
import sys
from pathlib import Path
from typing import Dict, List, Optional, Sequence, Union

import yaml
from mcap.exceptions import McapError
from mcap.records import Channel, Message, Metadata, Schema
from mcap.stream_reader import CRCValidationError, StreamReader
from mcap.writer import CompressionType, IndexType, Writer

from spacecraft_sim.bag.errors import BagError
from spacecraft_sim.bag.metadata import (CUSTOM_DATA_RECORD, LIBRARY, MCAP_MAGIC, Topic, bagfile_metadata,
                                         dump_yaml, qos_list, write_text_atomic)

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

    topics: Dict[int, Topic] = {}
    for cid, channel in channels.items():
        schema = schemas.get(channel.schema_id)
        msgtype = schema.name if schema is not None else ''
        try:
            qos = qos_list(channel.metadata.get('offered_qos_profiles', ''))
        except BagError:
            qos = []
        topics[cid] = Topic(channel.topic, msgtype, qos,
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
    meta = bagfile_metadata(file_name, list(topics.values()), start_ns, end_ns, custom)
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
                'serialized_metadata': dump_yaml(meta['rosbag2_bagfile_information'])})
            writer.finish()
            fh.flush()
            os.fsync(fh.fileno())
        if keep_original:
            backup = mcap_path.with_name(mcap_path.name + '.truncated')
            os.replace(mcap_path, backup)
        os.replace(tmp, mcap_path)
    write_text_atomic(bag / 'metadata.yaml', dump_yaml(meta))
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
