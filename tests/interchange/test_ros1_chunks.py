"""ROS 1 bags read a chunk at a time (ssmr_cli.interchange.ros1_chunks): the messages rosbags'
own reader yields, in its order, on bags written by rosbags (overlapping chunks, ties,
compressions, two connections on one topic) and by the real ``rosbag record`` and
``rosbag compress``; hostile bags refused in one line naming the record, nothing written;
and an import's peak memory that does not grow with the bag's message count."""

from __future__ import annotations

import itertools
import random
import signal
import struct
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pandas as pd
import pytest
import yaml
from rosbags.rosbag1 import Reader, Writer
from rosbags.rosbag1.reader import Header
from rosbags.typesys import Stores, get_typestore

from ssmr_cli.config.interchange import ImportConfig
from ssmr_cli.errors import DataError
from ssmr_cli.interchange.bag_import import import_bag
from ssmr_cli.interchange.ros1_chunks import ChunkReader

from ..links.ros.rosgraph import Child, RosCore, require_ros, stop_recorder, wait_until
from .bags import T0_NS, write_rosaria_bag

TS = get_typestore(Stores.ROS1_NOETIC)
NAVSAT = {"ground_truth": {"topic": "/rtk/fix"}}
Listing = list[tuple[int, str, int, bytes]]


def _listing(cls: type[Reader], path: Path,
             pick: Callable[[list[Any]], list[Any]] = lambda cs: cs, **kw: Any) -> Listing:
    with cls(path) as reader:
        conns = pick(list(reader.connections))
        return [(c.id, c.topic, t, bytes(d)) for c, t, d in reader.messages(conns, **kw)]


def _same_as_rosbags(path: Path) -> int:
    """The chunk reader yields rosbags' messages in rosbags' order: all connections, a subset
    in reverse order (ties go to the connection asked for first), and a time window."""
    with Reader(path) as ref, ChunkReader(path) as new:
        def summary(r: Reader) -> dict[str, Any]:
            return {t: (i.msgtype, i.msgdef, i.msgcount, [c.id for c in i.connections])
                    for t, i in r.topics.items()}

        assert summary(new) == summary(ref)
        assert [(c.id, c.topic, c.msgcount) for c in new.connections] == [
            (c.id, c.topic, c.msgcount) for c in ref.connections]
        mid = (ref.start_time + ref.end_time) // 2
    every = _listing(ChunkReader, path)
    assert every == _listing(Reader, path)
    with Reader(path) as ref:
        assert len(every) == sum(c.msgcount for c in ref.connections)

    def rev(cs: list[Any]) -> list[Any]:
        return cs[::-2]

    assert _listing(ChunkReader, path, rev) == _listing(Reader, path, rev)
    window = {"start": mid - 10**9, "stop": mid + 10**9}
    assert _listing(ChunkReader, path, rev, **window) == _listing(Reader, path, rev, **window)
    return len(every)


def _shuffled_bag(path: Path, compression: Writer.CompressionFormat | None = None) -> Path:
    """Small chunks whose time ranges overlap (messages written up to 0.3 s out of time
    order), equal stamps across topics and within one, two connections on one topic."""
    rng = random.Random(7)
    f64, twist = TS.types["std_msgs/msg/Float64"], TS.types["geometry_msgs/msg/Twist"]
    vec = TS.types["geometry_msgs/msg/Vector3"]
    writer = Writer(path)
    writer.chunk_threshold = 600  # bytes: a few dozen messages a chunk
    if compression is not None:
        writer.set_compression(compression)
    writer.open()
    a = writer.add_connection("/a", "std_msgs/msg/Float64", typestore=TS)
    a2 = writer.add_connection("/a", "std_msgs/msg/Float64", typestore=TS, callerid="/other")
    b = writer.add_connection("/b", "geometry_msgs/msg/Twist", typestore=TS)
    events = []
    for i in range(1500):
        t = T0_NS + (i // 3) * 10_000_000  # three messages per stamp
        conn = (a, a2, b)[rng.randrange(3)]
        if conn is b:
            data = TS.serialize_ros1(twist(linear=vec(x=float(i), y=0.0, z=0.0),
                                           angular=vec(x=0.0, y=0.0, z=0.5)), conn.msgtype)
        else:
            data = TS.serialize_ros1(f64(data=float(i)), conn.msgtype)
        events.append((t + rng.randrange(300_000_000), conn, t, data))
    for _, conn, t, data in sorted(events, key=lambda e: e[0]):  # written in arrival order
        writer.write(conn, t, data)
    writer.close()
    return path


@pytest.mark.parametrize("compression", [None, Writer.CompressionFormat.BZ2,
                                         Writer.CompressionFormat.LZ4])
def test_overlapping_chunks_come_out_in_rosbags_order(tmp_path: Path,
                                                      compression: Any) -> None:
    bag = _shuffled_bag(tmp_path / "shuffled.bag", compression)
    with Reader(bag) as ref:
        infos = sorted(ref.chunk_infos, key=lambda c: c.start_time)
    assert len(infos) > 20
    assert sum(x.end_time > y.start_time for x, y in itertools.pairwise(infos)) > 10
    assert _same_as_rosbags(bag) == 1500


def test_the_import_test_bag_reads_as_rosbags_reads_it(drive_log: pd.DataFrame,
                                                       tmp_path: Path) -> None:
    bag = write_rosaria_bag(drive_log, tmp_path / "rec.bag", "ros1")
    assert _same_as_rosbags(bag) > 2500


# --- bags of the real rosbag -------------------------------------------------------------
@pytest.fixture(scope="module")
def recorded(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """``rosbag record`` (small chunks, and with --lz4) of two ``rostopic pub`` publishers on
    a roscore of its own, ``rosbag compress --bz2`` of it, and a recording killed with
    SIGKILL (its .active file: no index)."""
    require_ros()
    tmp = tmp_path_factory.mktemp("rosbag-record")
    core = RosCore(tmp)
    pubs, recs = [], []
    try:
        env = core.env
        pubs = [Child(["rostopic", "pub", "-r", "200", "/fast", "std_msgs/Float64",
                       "data: 1.5"], env, tmp / "pub-fast.out"),
                Child(["rostopic", "pub", "-r", "30", "/cmd", "geometry_msgs/Twist",
                       "{linear: {x: 0.4}, angular: {z: 0.1}}"], env, tmp / "pub-cmd.out")]
        recs = [Child(["rosbag", "record", "--chunksize=4", "-O", str(tmp / name), *args,
                       "/fast", "/cmd"], env, tmp / f"{name}.out")
                for name, args in (("plain.bag", []), ("lz4.bag", ["--lz4"]),
                                   ("killed.bag", []))]
        for name in ("plain", "lz4", "killed"):
            wait_until(lambda n=name: (tmp / f"{n}.bag.active").exists(), 60.0,
                       "rosbag record")

        def recorded() -> bool:  # (rosbag's output is buffered: its log says nothing yet)
            return all((tmp / f"{n}.bag.active").stat().st_size > 60_000
                       for n in ("plain", "lz4", "killed"))

        wait_until(recorded, 120.0, "60 kB recorded by each")
        recs[2].stop(signal.SIGKILL)
        for rec, name in zip(recs[:2], ("plain.bag", "lz4.bag"), strict=True):
            stop_recorder(rec, tmp / name)  # rosbag writes its index on SIGINT
    finally:
        for child in [*pubs, *recs]:
            child.stop()
        core.stop()
    out = {"plain": tmp / "plain.bag", "lz4": tmp / "lz4.bag"}
    assert all(p.is_file() for p in out.values()), [r.text() for r in recs]
    bz2 = tmp / "bz2.bag"
    bz2.write_bytes(out["plain"].read_bytes())
    subprocess.run(["rosbag", "compress", "--bz2", "-q", str(bz2)], check=True, timeout=120,
                   env=env, capture_output=True)
    out["bz2"] = bz2
    killed = tmp / "killed-active.bag"  # ".bag": as a user would name it to import it
    (tmp / "killed.bag.active").rename(killed)
    out["killed"] = killed
    return out


@pytest.mark.parametrize("name", ["plain", "lz4", "bz2"])
def test_bags_of_rosbag_record_and_compress_read_as_rosbags_reads_them(
        recorded: dict[str, Path], name: str) -> None:
    with Reader(recorded[name]) as ref:
        infos = list(ref.chunk_infos)
        # rosbag record's small chunks: the merge crosses chunks (rosbag compress writes
        # its default 768 KB ones: one, here)
        assert len(infos) > (0 if name == "bz2" else 3)
    with recorded[name].open("rb") as fh:  # the compression rosbag wrote
        fh.seek(infos[0].pos)
        assert Header.read(fh).get_string("compression") == {"plain": "none"}.get(name, name)
    assert _same_as_rosbags(recorded[name]) > 300


def test_a_recording_killed_before_its_index_is_refused(recorded: dict[str, Path],
                                                        tmp_path: Path) -> None:
    cfg = {"bag": str(recorded["killed"]), "out": str(tmp_path / "run")}
    with pytest.raises(DataError, match=r"killed-active\.bag: cannot read as a ROS 1 or ROS 2 "
                                        r"bag: Bag is not indexed \(rosbag reindex it"):
        import_bag(ImportConfig(**cfg))
    assert not (tmp_path / "run").exists()


# --- hostile bags ------------------------------------------------------------------------
def _recompressed(src: Path, dst: Path, fmt: Writer.CompressionFormat | None) -> Path:
    """``src``'s connections and messages written again by rosbags (``fmt`` compression)."""
    writer = Writer(dst)
    writer.chunk_threshold = 1 << 16  # a dozen chunks
    if fmt is not None:
        writer.set_compression(fmt)
    writer.open()
    with Reader(src) as reader:
        conns = {c.id: writer.add_connection(c.topic, c.msgtype, msgdef=c.msgdef.data,
                                             md5sum=c.digest) for c in reader.connections}
        for c, t, data in reader.messages():
            writer.write(conns[c.id], t, data)
    writer.close()
    return dst


def _chunks(path: Path) -> list[Any]:
    with Reader(path) as reader:
        return sorted(reader.chunk_infos, key=lambda c: c.pos)


def _field(blob: bytearray, name: bytes, after: int = 0) -> int:
    """Where the value of record header field ``name`` starts, first after ``after``."""
    i = blob.index(name + b"=", after)
    return i + len(name) + 1


def _truncated(blob: bytearray, chunks: list[Any]) -> None:
    del blob[chunks[2].pos + 100:]


def _data_too_long(blob: bytearray, chunks: list[Any]) -> None:
    pos = chunks[1].pos
    (header_len,) = struct.unpack_from("<I", blob, pos)
    struct.pack_into("<I", blob, pos + 4 + header_len, len(blob))


def _corrupt(blob: bytearray, chunks: list[Any]) -> None:
    pos = chunks[1].pos
    (header_len,) = struct.unpack_from("<I", blob, pos)
    start = pos + 8 + header_len
    for i in range(start + 10, start + 400, 37):
        blob[i] ^= 0x5A


def _lz4_magic(blob: bytearray, chunks: list[Any]) -> None:
    pos = chunks[1].pos
    (header_len,) = struct.unpack_from("<I", blob, pos)
    blob[pos + 8 + header_len] ^= 0xFF  # the frame's magic number


def _message_op(blob: bytearray, chunks: list[Any]) -> None:
    blob[_field(blob, b"op", _field(blob, b"time", chunks[1].pos) - 40)] = 0x09


def _chunk_op(blob: bytearray, chunks: list[Any]) -> None:
    blob[_field(blob, b"op", chunks[1].pos)] = 0x09


def _unindexed(blob: bytearray, chunks: list[Any]) -> None:
    struct.pack_into("<Q", blob, _field(blob, b"index_pos"), 0)


def _info_starts_late(blob: bytearray, chunks: list[Any]) -> None:
    at = blob.rindex(b"chunk_pos=" + struct.pack("<Q", chunks[1].pos))
    start = _field(blob, b"start_time", at - 60)
    (sec,) = struct.unpack_from("<I", blob, start)
    struct.pack_into("<I", blob, start, sec + 1)


def _info_count(blob: bytearray, chunks: list[Any]) -> None:
    at = blob.rindex(b"chunk_pos=" + struct.pack("<Q", chunks[1].pos))
    (header_len,) = struct.unpack_from("<I", blob, blob.rindex(b"op=\x06", 0, at + 20) - 8)
    data = blob.rindex(b"op=\x06", 0, at + 20) - 8 + 4 + header_len + 4
    (count,) = struct.unpack_from("<I", blob, data + 4)
    struct.pack_into("<I", blob, data + 4, count + 1)


CHUNK = r"the chunk at byte \d+"
AT_READ = (r"cannot read the bag's messages: " + CHUNK
           + r" \(messages at 17000000\d\d\.\d00000000\.\.")
AT_OPEN = r"cannot read as a ROS 1 or ROS 2 bag: "
HOSTILE: dict[str, tuple[Writer.CompressionFormat | None, Callable[..., None], str]] = {
    "truncated": (None, _truncated, AT_OPEN + r"Bag index \(at byte \d+\) is past the end "
                  r"of the file \(\d+ bytes\): the bag is truncated\.$"),
    "data-too-long": (None, _data_too_long, AT_OPEN + CHUNK + r": its data \(\d+ bytes\) "
                      r"runs past the end of the file \(\d+ bytes\): the bag is truncated"),
    "corrupt-bz2": (Writer.CompressionFormat.BZ2, _corrupt,
                    AT_READ + r".*: cannot decompress it \(bz2\): Invalid data stream"),
    "corrupt-lz4": (Writer.CompressionFormat.LZ4, _lz4_magic,
                    AT_READ + r".*: cannot decompress it \(lz4\): .*frameType_unknown"),
    "message-op": (None, _message_op, AT_READ + r".*: a record of op 0x09 at byte \d+ of its "
                   r"data, where only message data \(0x02\) and connections \(0x07\) belong"),
    "chunk-op": (None, _chunk_op, AT_OPEN + CHUNK + r": a record of op 0x09 where a chunk "
                 r"record \(0x05\) belongs"),
    "unindexed": (None, _unindexed, AT_OPEN + r"Bag is not indexed"),
    "info-starts-late": (None, _info_starts_late, AT_READ + r".*: a message at 17000000\d\d\."
                         r"\d00000000 s, outside the time range its chunk info gives"),
    "info-count": (None, _info_count, AT_OPEN + CHUNK + r": its index lists \d+ message\(s\) "
                   r"of connection \d+, its chunk info \d+"),
}


@pytest.mark.parametrize("name", list(HOSTILE))
def test_a_hostile_ros1_bag_is_one_line_naming_the_record_and_nothing_is_written(
        name: str, drive_log: pd.DataFrame, tmp_path: Path) -> None:
    fmt, edit, message = HOSTILE[name]
    plain = write_rosaria_bag(drive_log, tmp_path / "plain.bag", "ros1")
    bag = _recompressed(plain, tmp_path / f"{name}.bag", fmt)
    plain.unlink()
    chunks = _chunks(bag)
    assert len(chunks) >= 3
    blob = bytearray(bag.read_bytes())
    edit(blob, chunks)
    bag.write_bytes(bytes(blob))
    with pytest.raises(DataError, match=f"^{bag}: {message}") as err:
        import_bag(ImportConfig(bag=str(bag), out=str(tmp_path / "run"), topics=NAVSAT))
    assert "\n" not in str(err.value)
    assert sorted(p.name for p in tmp_path.iterdir()) == [bag.name]  # nothing written


# --- memory ------------------------------------------------------------------------------
def _flooded(drive_log: pd.DataFrame, path: Path, n: int) -> Path:
    """The drive's bag with ``n`` more std_msgs/Float64 messages, spread over it, on a topic
    the import does not read (rosbags' reader indexes them all the same)."""
    def edit(bag: Any, msgs: dict[str, list[tuple[int, Any]]]) -> None:
        f64 = bag.types["std_msgs/msg/Float64"]
        t = [tk for tk, _ in msgs["/RosAria/cmd_vel"]]
        span = t[-1] - t[0]
        msgs["/flood"] = [(t[0] + span * i // n, f64(data=float(i))) for i in range(n)]
    return write_rosaria_bag(drive_log, path, "ros1", edit=edit,
                             types={"/flood": "std_msgs/msg/Float64"})


#: the child: import the YAML, then print its own peak resident size (VmHWM: wait4's
#: ru_maxrss would carry this test process's size at the fork)
CHILD = """
import sys
from ssmr_cli.interchange.bag_import import import_from_yaml
import_from_yaml(sys.argv[1])
with open("/proc/self/status") as f:
    print(next(line.split()[1] for line in f if line.startswith("VmHWM:")))
"""


def peak_rss_mb(bag: Path, out: Path, env: dict[str, str] | None = None) -> float:
    """Peak resident memory (MB) of an import of ``bag`` in a child process."""
    cfg = out.with_suffix(".yaml")
    cfg.write_text(yaml.safe_dump({"bag": str(bag), "out": str(out), "topics": NAVSAT}))
    # (from the run's folder: a checkout on PYTHONPATH is not shadowed by the working one)
    res = subprocess.run([sys.executable, "-c", CHILD, str(cfg)], capture_output=True,
                         cwd=out.parent, text=True, env=env, timeout=600)
    assert res.returncode == 0, res.stdout + res.stderr
    return int(res.stdout.split()[-1]) / 1024


def test_peak_memory_does_not_grow_with_the_message_count(drive_log: pd.DataFrame,
                                                          tmp_path: Path) -> None:
    """50,000 and 500,000 messages more: rosbags' reader kept ~150 bytes a message (its peak
    grew by 74 MB, 206 to 280 MB, with the 450,000 more); the chunk reader keeps the chunks
    it merges (200 and 199 MB)."""
    small = _flooded(drive_log, tmp_path / "small.bag", 50_000)
    large = _flooded(drive_log, tmp_path / "large.bag", 500_000)
    rss = [peak_rss_mb(bag, tmp_path / f"run-{bag.stem}") for bag in (small, large)]
    assert rss[1] - rss[0] < 15.0, rss
    a = pd.read_csv(tmp_path / "run-small" / "log.csv")
    b = pd.read_csv(tmp_path / "run-large" / "log.csv")
    pd.testing.assert_frame_equal(a, b)  # the flood is not read: the same log
