"""Hostile bags read by every tool: compression bombs, FIFOs, links out of the bag, files
listed twice. Each is one line and exit status 2, within a stated memory bound, never a hang.

The bombs are real files on disk: an MCAP file whose one chunk holds 1 GiB of zeros, stored
in 32 KB (zstd) or 4.4 MB (lz4), with a true or a lying ``uncompressed_size``, with and
without a summary section; each tool runs in a child whose peak RSS is measured.
"""

from __future__ import annotations

import os
import resource
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import lz4.frame
import pytest
import zstandard
from mcap.data_stream import RecordBuilder
from mcap.records import (
    Channel,
    Chunk,
    ChunkIndex,
    DataEnd,
    Footer,
    Header,
    MessageIndex,
    Schema,
    Statistics,
)

from blade_rig_sim.bags.chunkscan import MAX_CHUNK_BYTES
from tests.rig_harness import next_domain
from tests.test_hardening import SAMPLE, run_cli

MAGIC = b"\x89MCAP0\r\n"
GIB = 1 << 30
#: What one tool may take reading a bomb: its own start-up (≈ 180 MB with numba and numpy)
#: and at most the chunk's claim, here 64 MiB [MB].
RSS_BOUND_MB = 400


def _zeros_compressed(compression: str) -> bytes:
    piece = bytes(1 << 24)
    if compression == "zstd":
        z = zstandard.ZstdCompressor(level=1).compressobj(size=GIB)  # the frame says 1 GiB
        return b"".join([z.compress(piece) for _ in range(GIB // len(piece))] + [z.flush()])
    c = lz4.frame.LZ4FrameCompressor()
    return b"".join([c.begin()] + [c.compress(piece) for _ in range(GIB // len(piece))]
                    + [c.flush()])


def write_bomb(path: Path, compression: str, claimed: int, *, summary: bool) -> Path:
    """One chunk of 1 GiB zeros claiming ``claimed`` bytes, in an otherwise valid MCAP file."""
    b = RecordBuilder()
    Header(profile="ros2", library="hostile").write(b)
    schema = Schema(id=1, name="sensor_msgs/msg/JointState", encoding="ros2msg", data=b"")
    channel = Channel(id=1, schema_id=1, topic="/joint_states", message_encoding="cdr",
                      metadata={})
    schema.write(b)
    channel.write(b)
    chunk_at = len(MAGIC) + b.count
    data = _zeros_compressed(compression)
    Chunk(message_start_time=1, message_end_time=2, uncompressed_size=claimed,
          uncompressed_crc=0, compression=compression, data=data).write(b)
    chunk_length = len(MAGIC) + b.count - chunk_at
    index_at = len(MAGIC) + b.count
    MessageIndex(channel_id=1, records=[(1, 0)]).write(b)
    index_length = len(MAGIC) + b.count - index_at
    DataEnd(data_section_crc=0).write(b)
    summary_start = len(MAGIC) + b.count
    if summary:
        schema.write(b)
        channel.write(b)
        Statistics(message_count=1, schema_count=1, channel_count=1, attachment_count=0,
                   metadata_count=0, chunk_count=1, message_start_time=1, message_end_time=2,
                   channel_message_counts={1: 1}).write(b)
        ChunkIndex(message_start_time=1, message_end_time=2, chunk_start_offset=chunk_at,
                   chunk_length=chunk_length, message_index_offsets={1: index_at},
                   message_index_length=index_length, compression=compression,
                   compressed_size=len(data), uncompressed_size=claimed).write(b)
    Footer(summary_start=summary_start if summary else 0, summary_offset_start=0,
           summary_crc=0).write(b)
    path.mkdir()
    file = path / f"{path.name}_0.mcap"
    file.write_bytes(MAGIC + b.end() + MAGIC)  # type: ignore[no-untyped-call]
    return path


def run_child(*args: str) -> tuple[int, str, float]:
    """``blade-rig ARGS`` in a child: (exit status, stderr, the child's peak RSS in MB)."""
    # VmHWM is this process image's own peak; getrusage's ru_maxrss would include the parent's
    # at the fork (Linux carries it across exec)
    script = ("import re, sys\nfrom blade_rig_sim.tools.cli import main\n"
              "code = main(sys.argv[1:])\n"
              "hwm = re.search(r'VmHWM:\\s+(\\d+)', open('/proc/self/status').read())[1]\n"
              "print('peak_rss_kb', hwm, file=sys.stderr)\nsys.exit(code)\n")
    done = subprocess.run([sys.executable, "-c", script, *args], check=False, capture_output=True,
                          text=True, timeout=300,
                          env={**os.environ, "ROS_DOMAIN_ID": str(next_domain())})
    lines = done.stderr.strip().splitlines()
    rss = float(lines[-1].split()[1]) / 1024 if lines and lines[-1].startswith("peak") else -1
    return done.returncode, "\n".join(lines[:-1]), rss


BOMBS = [("zstd", GIB, True), ("zstd", 64 << 20, True), ("zstd", 64 << 20, False),
         ("lz4", 64 << 20, True), ("lz4", 64 << 20, False)]


@pytest.fixture(scope="module")
def bombs(tmp_path_factory: pytest.TempPathFactory) -> Iterator[list[Path]]:
    base = tmp_path_factory.mktemp("bombs")
    yield [write_bomb(base / f"{c}-{claim >> 20}-{'indexed' if s else 'bare'}", c, claim,
                      summary=s) for c, claim, s in BOMBS]


@pytest.mark.integration
@pytest.mark.parametrize("tool", ["info", "analyze", "replay", "repair"])
def test_a_compression_bomb_is_one_line_within_the_memory_bound(
        bombs: list[Path], tool: str) -> None:
    for bag in bombs:
        args = {"info": ("bag", "info", str(bag)), "analyze": ("analyze", str(bag)),
                "replay": ("replay", str(bag)), "repair": ("bag", "repair", str(bag))}[tool]
        code, err, rss = run_child(*args)
        assert 0 < rss < RSS_BOUND_MB, (bag.name, rss)
        if tool == "info" and bag.name.endswith("indexed"):
            assert code == 0, err  # read from the summary alone: no chunk is decompressed
            continue
        assert code == 2 and len(err.splitlines()) == 1, (bag.name, code, err)
        assert "claims" in err, (bag.name, err)


def test_the_chunk_bound_is_what_the_docs_state() -> None:
    assert MAX_CHUNK_BYTES == 256 << 20


def test_a_fifo_in_a_bag_folder_is_refused_not_read(tmp_path: Path) -> None:
    bag = tmp_path / "fifo"
    bag.mkdir()
    os.mkfifo(bag / "x_0.mcap")
    for args in (("bag", "info", str(bag)), ("analyze", str(bag)), ("replay", str(bag)),
                 ("bag", "info", str(bag / "x_0.mcap"))):
        code, err = run_cli(*args)
        assert code == 2 and "not a regular file" in err and len(err.splitlines()) == 1, err


def test_a_link_out_of_the_bag_is_refused(tmp_path: Path) -> None:
    outside = tmp_path / "elsewhere.mcap"
    outside.write_bytes((SAMPLE / "sample_0.mcap").read_bytes())
    bag = tmp_path / "linked"
    bag.mkdir()
    (bag / "metadata.yaml").write_text((SAMPLE / "metadata.yaml").read_text())
    (bag / "sample_0.mcap").symlink_to(outside)
    code, err = run_cli("bag", "info", str(bag))
    assert code == 2 and "outside the bag" in err, err
    (bag / "sample_0.mcap").unlink()  # a link inside the bag is fine
    (bag / "real.mcap").write_bytes(outside.read_bytes())
    (bag / "sample_0.mcap").symlink_to(bag / "real.mcap")
    assert run_cli("bag", "info", str(bag))[0] == 0


def test_a_file_listed_twice_is_refused(tmp_path: Path) -> None:
    bag = tmp_path / "twice"
    bag.mkdir()
    (bag / "sample_0.mcap").write_bytes((SAMPLE / "sample_0.mcap").read_bytes())
    text = (SAMPLE / "metadata.yaml").read_text()
    assert text.count("- sample_0.mcap") == 1
    (bag / "metadata.yaml").write_text(text.replace("  - sample_0.mcap",
                                                    "  - sample_0.mcap\n  - sample_0.mcap"))
    code, err = run_cli("bag", "info", str(bag))
    assert code == 2 and "more than once" in err, err


@pytest.mark.integration
def test_peak_rss_is_read_from_the_child_not_this_process() -> None:
    before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    code, _, rss = run_child("bag", "info", str(SAMPLE))
    assert code == 0 and rss > 50
    assert resource.getrusage(resource.RUSAGE_SELF).ru_maxrss == before


@pytest.mark.integration
def test_a_joint_state_of_ten_million_names_is_refused_before_it_is_decoded(
        tmp_path: Path) -> None:
    bag = tmp_path / "huge"
    script = ("import sys\nfrom blade_rig_sim.bags import cdr\n"
              "from blade_rig_sim.bags.writer import BagWriter\n"
              "names = [f'j{i}' for i in range(10_000_000)]\n"
              "huge = cdr.joint_state(0, 0, names, [0.0] * len(names), [], [])\n"
              "with BagWriter(sys.argv[1]) as w:\n"
              "    w.add_topic('/joint_states', cdr.JOINT_STATE)\n"
              "    for k in range(2):\n"
              "        w.write('/joint_states', k * 1_000_000, huge)\n")
    subprocess.run([sys.executable, "-c", script, str(bag)], check=True, timeout=300)
    code, err, rss = run_child("analyze", str(bag))
    assert code == 2 and "more than the 1048576 read here" in err, err
    assert 0 < rss < RSS_BOUND_MB + 250, rss  # the 236 MB chunk, never the decoded names
