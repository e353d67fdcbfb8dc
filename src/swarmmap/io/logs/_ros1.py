"""A ROS 1 bag (format 2.0) walked chunk by chunk, for :mod:`swarmmap.io.logs.rosbag`."""
from __future__ import annotations

import struct
from dataclasses import dataclass
from pathlib import Path


@dataclass(frozen=True)
class Connection:
    topic: str
    msgtype: str


class Ros1Walker:
    """A ROS 1 bag (format 2.0) read front to back one chunk at a time: the part of an AnyReader
    that :mod:`swarmmap.io.logs.rosbag` uses (``connections``, ``messages``, ``deserialize``, ``is2``). Written
    by hand because rosbags' ROS 1 reader holds the bag's whole message index (196 MB after opening
    a 1e6-message bag against 44 MB for 1e5, docs/notes/import.md), and a long bag must import in
    flat memory. Only the records needed are parsed: the bag header, the connection records at its
    index position, and the message data records inside the (none, bz2 or lz4) chunks."""

    is2 = False

    def __init__(self, path: Path):
        self.path = path
        self.f = open(path, "rb")
        try:
            self._open()
        except BaseException:
            self.f.close()
            raise

    def _open(self) -> None:
        if self.f.read(13) != b"#ROSBAG V2.0\n":
            raise ValueError("not a ROS 1 bag of format 2.0")
        head, _ = self._record()
        self.data_start = self.f.tell()
        self.index_pos = struct.unpack("<Q", head[b"index_pos"])[0]
        count = struct.unpack("<I", head[b"conn_count"])[0]
        self.f.seek(self.index_pos)
        self.conns: dict[int, Connection] = {}
        while len(self.conns) < count:
            head, data = self._record()
            if head[b"op"] == b"\x07":
                fields = self._fields(data)
                msgtype = fields[b"type"].decode()
                pkg, _, name = msgtype.partition("/")
                self.conns[struct.unpack("<I", head[b"conn"])[0]] = Connection(head[b"topic"].decode(),
                                                                                 f"{pkg}/msg/{name}")
        self.connections = list(self.conns.values())

    @staticmethod
    def _fields(buf: bytes) -> dict:
        out, k = {}, 0
        while k < len(buf):
            n = struct.unpack_from("<I", buf, k)[0]
            name, _, value = buf[k + 4:k + 4 + n].partition(b"=")
            out[name] = value
            k += 4 + n
        if k != len(buf):
            raise struct.error("a record header runs past its end")
        return out

    def _record(self, src=None):
        f = src or self.f
        n = struct.unpack("<I", f.read(4))[0]
        head = self._fields(f.read(n))
        size = struct.unpack("<I", f.read(4))[0]
        data = f.read(size)
        if len(data) != size:
            raise struct.error("the bag ends inside a record")
        return head, data

    def messages(self, connections=()):
        """(connection, receive time ns, raw message bytes) of the messages on ``connections``, in
        the bag's order."""
        import bz2
        import io

        wanted = {id_ for id_, c in self.conns.items() if c in connections}
        self.f.seek(self.data_start)
        while self.f.tell() < self.index_pos:
            head, data = self._record()
            if head[b"op"] != b"\x05":  # only chunks hold messages; index data and others are skipped
                continue
            kind = head.get(b"compression", b"none")
            if kind == b"bz2":
                data = bz2.decompress(data)
            elif kind == b"lz4":
                import lz4.frame

                data = lz4.frame.decompress(data)
            elif kind != b"none":
                raise ValueError(f"chunk compression {kind.decode()!r}")
            chunk = io.BytesIO(data)
            while chunk.tell() < len(data):
                h, raw = self._record(chunk)
                if h[b"op"] == b"\x02":
                    conn = struct.unpack("<I", h[b"conn"])[0]
                    if conn in wanted:
                        sec, nsec = struct.unpack("<II", h[b"time"])
                        yield self.conns[conn], sec * 10 ** 9 + nsec, raw

    def deserialize(self, raw, msgtype):
        from rosbags.typesys import Stores, get_typestore

        return get_typestore(Stores.ROS1_NOETIC).deserialize_ros1(raw, msgtype)

    def close(self):
        self.f.close()
