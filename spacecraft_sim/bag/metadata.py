"""The bag layout shared by the writer and crash recovery: the MCAP constants, offered QoS
profiles in rosbag2's ``metadata.yaml`` (version 9) spelling, the ``metadata.yaml`` document
itself and the atomic text write used for it.

``metadata.yaml`` follows rosbag2 (Jazzy) ``rosbag2_bagfile_information`` version 9: storage
``mcap``, one ``topics_with_message_count`` entry per topic (name, type, serialization format
``cdr``, offered QoS profiles, type description hash), one relative file, ``custom_data`` and
``ros_distro``.
"""
from __future__ import annotations

import dataclasses
import os
from pathlib import Path
from typing import Any, Dict, List, Mapping, Optional, Sequence, Union

import yaml

from spacecraft_sim.bag.errors import BagError

ROSBAG2_VERSION = 9          # rosbag2_bagfile_information version written by Jazzy
ROS_DISTRO = 'jazzy'
LIBRARY = 'spacecraft_sim.bag'
MCAP_MAGIC = b'\x89MCAP0\r\n'
DEFAULT_CHUNK_SIZE = 256 * 1024
CUSTOM_DATA_RECORD = 'spacecraft_sim/custom_data'   # MCAP metadata record written at open
INFINITE_NS = 2**63 - 1      # rmw's "infinite" duration (9223372036 s 854775807 ns)

QosProfiles = Union[None, str, Sequence[Mapping[str, Any]]]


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


def qos_list(profiles: QosProfiles) -> List[Dict[str, Any]]:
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


def qos_yaml(profiles: List[Dict[str, Any]]) -> str:
    if not profiles:
        return ''
    return yaml.safe_dump(profiles, sort_keys=False, default_flow_style=False).strip()


# --------------------------------------------------------------------------------------------
# metadata.yaml

@dataclasses.dataclass
class Topic:
    name: str
    msgtype: str
    qos: List[Dict[str, Any]]
    type_hash: str
    channel_id: int = 0
    count: int = 0


def bagfile_metadata(file_name: str, topics: Sequence[Topic], start_ns: Optional[int],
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


def dump_yaml(data: Any) -> str:
    return yaml.safe_dump(data, sort_keys=False, default_flow_style=False)


def write_text_atomic(path: Path, text: str) -> None:
    tmp = path.with_name(path.name + '.tmp')
    with open(tmp, 'w', encoding='utf-8') as fh:
        fh.write(text)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)
