"""A rosbag2 bag written in one-second files, so a killed recorder loses at most the last second.

rosbags' Writer completes a storage file only on ``close()`` (mcap: the summary and footer;
sqlite3: the one transaction) and writes metadata.yaml then, so after a SIGKILL nothing of the bag
can be read. ``SegmentedWriter`` has the same calls (``open``, ``add_connection``, ``write``,
``close``) and keeps one rosbags Writer per segment of ``split_s`` seconds: each segment is written
in a hidden directory inside the bag, closed by rosbags (a complete file), moved into the bag as
``<bag>_<n>.mcap`` / ``.db3`` and listed in the bag's metadata.yaml, which is rewritten atomically
(temp file + rename) after every segment -- the multi-file layout of rosbag2's own file splitting,
which rosbags, ``ros2 bag`` and ``tigerbug report`` read as one bag. A crash leaves at most the
current segment unfinished (in its hidden directory, not listed, ignored by readers).
"""
from __future__ import annotations

import os
import shutil
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml


class BagError(RuntimeError):
    """The bag cannot be created or written (one line, for the command line)."""


@dataclass
class _Topic:
    topic: str
    msgtype: str
    typestore: Any
    offered_qos_profiles: list
    count: int = 0
    meta: dict | None = None


@dataclass
class _Segment:
    writer: Any
    directory: Path
    opened: float
    conns: dict = field(default_factory=dict)     # topic key -> rosbags Connection
    counts: dict = field(default_factory=dict)    # topic key -> messages in this segment
    messages: int = 0


class SegmentedWriter:
    """See the module docstring. ``storage``: 'mcap' or 'sqlite3'."""

    def __init__(self, path: str | Path, storage: str = 'mcap', split_s: float = 1.0, version: int = 9,
                 clock=time.monotonic):
        self.path = Path(path)
        self.storage = storage
        self.split_s = split_s
        self.version = version
        self._clock = clock
        self._topics: dict[tuple[str, str], _Topic] = {}
        self._segment: _Segment | None = None
        self._files: list[dict] = []
        self._template: dict | None = None
        self._index = 0
        self._closed = False

    # ---- the Writer calls ----
    def open(self) -> None:
        if self.path.exists():
            raise BagError(f'{self.path} exists already; a bag needs a new directory')
        try:
            self.path.mkdir(parents=True)
        except OSError as exc:
            raise BagError(f'cannot create the bag directory {self.path}: {exc.strerror or exc}') from None
        self._start_segment()

    def add_connection(self, topic: str, msgtype: str, *, typestore=None, offered_qos_profiles=()):
        key = (topic, msgtype)
        if key not in self._topics:
            self._topics[key] = _Topic(topic, msgtype, typestore, list(offered_qos_profiles))
        return key

    def write(self, connection, timestamp: int, data: bytes) -> None:
        if self._closed:
            raise BagError('the bag is closed')
        if self._segment is not None and self._clock() - self._segment.opened >= self.split_s:
            self._finish_segment()
            self._start_segment()
        seg = self._segment
        conn = seg.conns.get(connection)
        if conn is None:
            t = self._topics[connection]
            conn = seg.writer.add_connection(t.topic, t.msgtype, typestore=t.typestore,
                                             offered_qos_profiles=t.offered_qos_profiles)
            seg.conns[connection] = conn
        seg.writer.write(conn, timestamp, data)
        seg.messages += 1
        seg.counts[connection] = seg.counts.get(connection, 0) + 1

    def flush(self) -> None:
        """Complete the current segment now if it is due (call it when idle, e.g. from a timer)."""
        if not self._closed and self._segment is not None and self._segment.messages \
                and self._clock() - self._segment.opened >= self.split_s:
            self._finish_segment()
            self._start_segment()

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        self._finish_segment()
        if not self._files:
            self._write_metadata()          # an empty bag is still a bag

    # ---- segments ----
    def _start_segment(self) -> None:
        from rosbags.rosbag2 import StoragePlugin, Writer
        plugin = StoragePlugin.MCAP if self.storage == 'mcap' else StoragePlugin.SQLITE3
        directory = self.path / f'.segment_{self._index}'
        writer = Writer(directory, version=self.version, storage_plugin=plugin)
        try:
            writer.open()
        except Exception as exc:  # noqa: BLE001 - rosbags raises its own and OSError
            raise BagError(f'cannot write the bag at {self.path}: {exc}') from None
        self._segment = _Segment(writer, directory, self._clock())

    def _finish_segment(self) -> None:
        seg, self._segment = self._segment, None
        if seg is None:
            return
        seg.writer.close()
        if not seg.messages:
            shutil.rmtree(seg.directory, ignore_errors=True)
            return
        info = yaml.safe_load((seg.directory / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
        source = seg.directory / info['relative_file_paths'][0]
        name = f'{self.path.name}_{self._index}{source.suffix}'
        os.replace(source, self.path / name)
        shutil.rmtree(seg.directory, ignore_errors=True)
        self._index += 1
        for key, n in seg.counts.items():
            self._topics[key].count += n                 # messages in the completed files
        entry = dict(info['files'][0])
        entry['path'] = name
        self._files.append(entry)
        for tm in info['topics_with_message_count']:
            meta = tm['topic_metadata']
            t = self._topics.get((meta['name'], meta['type']))
            if t is not None and t.meta is None:
                t.meta = meta
        self._template = info
        self._write_metadata()

    def _write_metadata(self) -> None:
        info = dict(self._template or _empty_info(self.storage, self.version))
        files = self._files
        start = min((f['starting_time']['nanoseconds_since_epoch'] for f in files), default=0)
        end = max((f['starting_time']['nanoseconds_since_epoch'] + f['duration']['nanoseconds']
                   for f in files), default=0)
        written = [t for t in self._topics.values() if t.meta is not None]
        info.update(
            files=files, relative_file_paths=[f['path'] for f in files],
            message_count=sum(f['message_count'] for f in files),
            starting_time={'nanoseconds_since_epoch': start}, duration={'nanoseconds': end - start},
            topics_with_message_count=[{'message_count': t.count, 'topic_metadata': t.meta}
                                       for t in written])
        tmp = self.path / '.metadata.yaml.tmp'
        tmp.write_text(yaml.safe_dump({'rosbag2_bagfile_information': info}, sort_keys=False))
        os.replace(tmp, self.path / 'metadata.yaml')


def _empty_info(storage: str, version: int) -> dict:
    return {'version': version, 'storage_identifier': storage, 'duration': {'nanoseconds': 0},
            'starting_time': {'nanoseconds_since_epoch': 0}, 'message_count': 0,
            'topics_with_message_count': [], 'compression_format': '', 'compression_mode': '',
            'relative_file_paths': [], 'files': [], 'custom_data': None, 'ros_distro': 'rosbags'}
