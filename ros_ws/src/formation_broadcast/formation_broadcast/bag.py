"""rosbag2-compatible MCAP bags: writer, reader helpers and recovery of a truncated file.

Writes what rosbag2's MCAP storage plugin (Jazzy) writes, with the ``mcap``
package's Writer and already-serialized CDR messages:

* header profile ``ros2``; one schema per type, named ``pkg/msg/Type``, encoding
  ``ros2msg``, data = the ``.msg`` text followed by every dependency, depth-first
  and once each, as ``"\\n" + "=" * 80 + "\\n" + "MSG: pkg/Type\\n" + text``
  (rosbag2_cpp's LocalMessageDefinitionSource, dependencies in sorted order);
* channels with ``message_encoding: cdr`` and metadata ``offered_qos_profiles``
  (YAML string, one entry per publisher) and ``topic_type_hash``;
* messages with ``log_time`` = receive time, ``publish_time`` = source time, sequence 0;
* chunks with message indexes, statistics and summary; a ``rosbag2`` metadata
  record whose ``serialized_metadata`` is the bag's ``metadata.yaml`` text;
* a bag directory ``<dir>/<name>_0.mcap`` plus ``metadata.yaml`` (version 9).

ROS-free: no rclpy import (ament_index_python finds the ``.msg`` files).
"""

import os
import re

import yaml
from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap.records import Channel, Message, Schema
from mcap.stream_reader import StreamReader
from mcap.writer import CompressionType, IndexType, Writer

SEPARATOR = '=' * 80
#: rosbag2_cpp's regex for field types in a .msg text.
FIELD_TYPE = re.compile(r'(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+')
PRIMITIVE_TYPES = {'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16',
                   'uint16', 'int32', 'uint32', 'int64', 'uint64', 'string'}
STORAGE_VERSION = 9
INFINITE_DURATION = {'sec': 9223372036, 'nsec': 854775807}


class BagError(ValueError):
    """A bag cannot be written or read (the message names the file)."""


def _default_share_directory(package):
    from ament_index_python.packages import get_package_share_directory
    return get_package_share_directory(package)


def _split_type(type_name):
    parts = type_name.split('/')
    if len(parts) == 2:
        return parts[0], 'msg', parts[1]
    if len(parts) == 3:
        return tuple(parts)
    raise BagError(f'type name {type_name!r} is not pkg/Type or pkg/msg/Type')


def message_definition(type_name, share_directory=_default_share_directory):
    """The rosbag2 ``ros2msg`` schema text of ``type_name`` (e.g. ``nav_msgs/msg/Odometry``).

    Parameters
    ----------
    type_name : str
    share_directory : callable
        ``package -> share folder`` (default: the ament index).

    Raises
    ------
    BagError
        When a ``.msg`` file of the type or a dependency is missing.
    """
    seen = set()
    texts = {}

    def load(name):
        if name not in texts:
            package, namespace, message = _split_type(name)
            path = os.path.join(share_directory(package), namespace, f'{message}.msg')
            try:
                with open(path, encoding='utf-8') as stream:
                    texts[name] = stream.read()
            except OSError:
                raise BagError(f'no .msg definition for {name} at {path}') from None
        return texts[name]

    def dependencies(name, text):
        package = _split_type(name)[0]
        found = set()
        for match in FIELD_TYPE.finditer(text):
            field_type = match.group(1)
            if field_type in PRIMITIVE_TYPES:
                continue
            found.add(field_type if '/' in field_type else f'{package}/{field_type}')
        return sorted(found)

    def expand(name):
        text = load(name)
        result = text
        for dependency in dependencies(name, text):
            if dependency not in seen:
                seen.add(dependency)
                result += '\n' + SEPARATOR + '\n' + f'MSG: {dependency}\n' + expand(dependency)
        return result

    return expand(type_name)


def _duration(nanoseconds):
    if nanoseconds is None:
        return dict(INFINITE_DURATION)
    return {'sec': int(nanoseconds // 1_000_000_000), 'nsec': int(nanoseconds % 1_000_000_000)}


def qos_profile_dict(history, depth, reliability, durability, deadline_ns=None,
                     lifespan_ns=None, liveliness='automatic', liveliness_lease_ns=None,
                     avoid_ros_namespace_conventions=False):
    """One offered QoS profile as rosbag2 (storage version 9) serialises it.

    Policy names are rmw's strings (``keep_last``, ``reliable``, ``best_effort``,
    ``volatile``, ``transient_local``, ``automatic``...); durations are
    ``{sec, nsec}``, ``None`` meaning infinite.
    """
    return {'history': history, 'depth': int(depth), 'reliability': reliability,
            'durability': durability, 'deadline': _duration(deadline_ns),
            'lifespan': _duration(lifespan_ns), 'liveliness': liveliness,
            'liveliness_lease_duration': _duration(liveliness_lease_ns),
            'avoid_ros_namespace_conventions': bool(avoid_ros_namespace_conventions)}


class BagWriter:
    """Write a rosbag2-style MCAP bag directory.

    Parameters
    ----------
    directory : str
        Bag folder to create (must not exist, or be empty).
    compression : str
        ``'none'`` (rosbag2's default) or ``'zstd'`` chunk compression.
    chunk_size : int
        Bytes after which a chunk is closed.
    max_chunk_age_ns : int
        A chunk is also closed once its first message is this old (bounds the loss
        on SIGKILL or power failure).
    share_directory : callable
        Where to find ``.msg`` files (default: the ament index).
    """

    def __init__(self, directory, compression='none', chunk_size=1024 * 1024,
                 max_chunk_age_ns=1_000_000_000, share_directory=_default_share_directory):
        if compression not in ('none', 'zstd'):
            raise BagError(f"compression must be 'none' or 'zstd', got {compression!r}")
        if os.path.exists(directory) and os.listdir(directory):
            raise BagError(f'bag directory {directory} exists and is not empty')
        try:
            os.makedirs(directory, exist_ok=True)
            self.name = os.path.basename(os.path.normpath(directory))
            self.file_name = f'{self.name}_0.mcap'
            self.path = os.path.join(directory, self.file_name)
            self.stream = open(self.path, 'wb')
        except OSError as error:
            raise BagError(f'cannot write bag {directory}: {error.strerror}') from None
        self.directory = directory
        self.compression = compression
        self.share_directory = share_directory
        self.max_chunk_age_ns = max_chunk_age_ns
        self.writer = Writer(self.stream, chunk_size=chunk_size,
                             compression=(CompressionType.ZSTD if compression == 'zstd'
                                          else CompressionType.NONE),
                             index_types=IndexType.ALL, use_chunking=True, use_statistics=True,
                             use_summary_offsets=True)
        self.writer.start(profile='ros2', library='formation_broadcast bag recorder')
        self.schemas = {}
        self.topics = {}
        self.counts = {}
        self.first_ns = None
        self.last_ns = None
        self.chunk_opened_ns = None
        self.closed = False

    def add_topic(self, topic, type_name, qos_profiles=(), type_hash='', definition=None,
                  extra_metadata=None):
        """Register a topic (its schema once per type); returns the channel id.

        ``definition`` overrides the schema text built from the ``.msg`` files;
        ``extra_metadata`` adds keys to the channel's metadata (rosbag2 ignores them).
        """
        if topic in self.topics:
            return self.topics[topic]['channel']
        if type_name not in self.schemas:
            if definition is None:
                definition = message_definition(type_name, self.share_directory)
            self.schemas[type_name] = self.writer.register_schema(
                name=type_name, encoding='ros2msg', data=definition.encode())
        profiles = [dict(p) for p in qos_profiles]
        channel = self.writer.register_channel(
            topic=topic, message_encoding='cdr', schema_id=self.schemas[type_name],
            metadata={'offered_qos_profiles': yaml.safe_dump(profiles, sort_keys=False)
                      if profiles else '',
                      'topic_type_hash': type_hash, **(extra_metadata or {})})
        self.topics[topic] = {'channel': channel, 'type': type_name, 'qos': profiles,
                              'hash': type_hash}
        self.counts[topic] = 0
        return channel

    def write(self, topic, data, log_time_ns, publish_time_ns):
        """Append one serialized message (the topic must have been added)."""
        self.writer.add_message(channel_id=self.topics[topic]['channel'], log_time=log_time_ns,
                                data=data, publish_time=publish_time_ns, sequence=0)
        self.counts[topic] += 1
        self.first_ns = log_time_ns if self.first_ns is None else min(self.first_ns, log_time_ns)
        self.last_ns = log_time_ns if self.last_ns is None else max(self.last_ns, log_time_ns)
        if self.chunk_opened_ns is None:
            self.chunk_opened_ns = log_time_ns
        elif log_time_ns - self.chunk_opened_ns >= self.max_chunk_age_ns:
            self.flush()

    def flush(self):
        """Close the open chunk and push it to the file (bounded loss on a crash)."""
        self.writer.flush()
        self.chunk_opened_ns = None

    def metadata(self):
        """The bag's ``rosbag2_bagfile_information`` (metadata.yaml content)."""
        start = self.first_ns or 0
        duration = (self.last_ns - self.first_ns) if self.first_ns is not None else 0
        total = sum(self.counts.values())
        return {'rosbag2_bagfile_information': {
            'version': STORAGE_VERSION,
            'storage_identifier': 'mcap',
            'duration': {'nanoseconds': duration},
            'starting_time': {'nanoseconds_since_epoch': start},
            'message_count': total,
            'topics_with_message_count': [
                {'topic_metadata': {'name': topic, 'type': info['type'],
                                    'serialization_format': 'cdr',
                                    'offered_qos_profiles': info['qos'],
                                    'type_description_hash': info['hash']},
                 'message_count': self.counts[topic]}
                for topic, info in self.topics.items()],
            'compression_format': 'zstd' if self.compression == 'zstd' else '',
            'compression_mode': 'MESSAGE' if self.compression == 'zstd' else '',
            'relative_file_paths': [self.file_name],
            'files': [{'path': self.file_name,
                       'starting_time': {'nanoseconds_since_epoch': start},
                       'duration': {'nanoseconds': duration}, 'message_count': total}],
            'custom_data': {},
            'ros_distro': 'jazzy',
        }}

    def close(self):
        """Write the rosbag2 metadata record, the summary, and metadata.yaml."""
        if self.closed:
            return
        text = yaml.safe_dump(self.metadata(), sort_keys=False)
        self.writer.add_metadata('rosbag2', {'serialized_metadata': text})
        self.writer.finish()
        self.stream.close()
        with open(os.path.join(self.directory, 'metadata.yaml'), 'w', encoding='utf-8') as out:
            out.write(text)
        self.closed = True


def bag_file(path):
    """The ``.mcap`` file of a bag directory (or ``path`` itself when it is a file)."""
    if os.path.isdir(path):
        files = sorted(f for f in os.listdir(path) if f.endswith('.mcap'))
        if not files:
            raise BagError(f'no .mcap file in {path}')
        return os.path.join(path, files[0])
    if not os.path.isfile(path):
        raise BagError(f'no bag at {path}')
    return path


def read_messages(path, topics=None):
    """Yield ``(topic, schema_name, log_time_ns, publish_time_ns, data)`` in log-time order."""
    with open(bag_file(path), 'rb') as stream:
        reader = make_reader(stream)
        for schema, channel, message in reader.iter_messages(topics=topics, log_time_order=True):
            yield channel.topic, schema.name, message.log_time, message.publish_time, message.data


def twist_frames(channels):
    """``{topic: 'body' | 'world'}`` of a bag's Odometry channels (``read_channels`` output):
    the recorder marks them ``twist_frame: body``; bags recorded before have no mark and
    world-frame twists."""
    return {topic: metadata.get('twist_frame', 'world')
            for topic, (schema, metadata) in channels.items() if schema == 'nav_msgs/msg/Odometry'}


def read_channels(path):
    """``{topic: (schema_name, channel metadata)}`` from a bag's summary."""
    with open(bag_file(path), 'rb') as stream:
        summary = make_reader(stream).get_summary()
    return {c.topic: (summary.schemas[c.schema_id].name, dict(c.metadata))
            for c in summary.channels.values()}


def read_time_range(path):
    """``(first, last)`` log time (ns) of a bag's messages from its summary, or None if empty."""
    with open(bag_file(path), 'rb') as stream:
        statistics = make_reader(stream).get_summary().statistics
    if statistics is None or statistics.message_count == 0:
        return None
    return statistics.message_start_time, statistics.message_end_time


def recover(source, destination_directory, share_directory=_default_share_directory):
    """Rebuild a valid, indexed bag from a truncated MCAP file.

    Reads the file record by record and keeps every message of every complete
    chunk (a chunk cut by the crash is dropped whole), then writes them into a new
    bag directory with the original schemas and channel metadata.

    Returns
    -------
    tuple of int
        ``(saved, skipped)``: messages saved, and messages skipped because their channel
        or schema record was lost.
    """
    schemas, channels, messages = {}, {}, []
    with open(bag_file(source), 'rb') as stream:
        try:
            for record in StreamReader(stream, skip_magic=False, emit_chunks=False).records:
                if isinstance(record, Schema):
                    schemas[record.id] = record
                elif isinstance(record, Channel):
                    channels[record.id] = record
                elif isinstance(record, Message):
                    messages.append(record)
        except (McapError, EOFError, ValueError, OSError):
            pass  # the truncated tail: everything before it is kept
    channels = {i: c for i, c in channels.items() if c.schema_id in schemas}
    usable = [m for m in messages if m.channel_id in channels]
    writer = BagWriter(destination_directory, share_directory=share_directory)
    for channel in channels.values():
        schema = schemas[channel.schema_id]
        qos_text = channel.metadata.get('offered_qos_profiles', '')
        qos = yaml.safe_load(qos_text) if qos_text else []
        extra = {k: v for k, v in channel.metadata.items()
                 if k not in ('offered_qos_profiles', 'topic_type_hash')}
        writer.add_topic(channel.topic, schema.name, qos or [],
                         channel.metadata.get('topic_type_hash', ''),
                         definition=schema.data.decode(), extra_metadata=extra)
    for message in sorted(usable, key=lambda m: m.log_time):
        writer.write(channels[message.channel_id].topic, message.data, message.log_time,
                     message.publish_time)
    writer.close()
    return len(usable), len(messages) - len(usable)
