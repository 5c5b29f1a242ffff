"""The checkpoint format: a magic header, a format version, a length and a checksum.

Truncated, bit-flipped, wrong-version or foreign bytes raise ValueError saying which;
the fixture written by an earlier build is still read exactly, and the fixture of an
older format version is refused by name.
"""

from __future__ import annotations

import json
import pickle
import struct
from pathlib import Path

import numpy as np
import pytest

import rlpf

FIXTURES = Path(__file__).parent / "fixtures"
HEADER = 22  # magic 4, version 2, length 8, checksum 8


@pytest.fixture(scope="module")
def blob() -> bytes:
    opt = rlpf.RLPF([[-1.0, 1.0], [0.0, 5.0]], seed=11, variant="sir", capacity=16)
    for _ in range(40):
        t = opt.ask()
        opt.tell(t, float(-np.sum(t**2)))
    return bytes(opt.to_bytes())


def _refused(data: bytes, *words: str) -> str:
    with pytest.raises(ValueError) as info:
        rlpf.RLPF.from_bytes(data)
    message = str(info.value)
    assert message.startswith("cannot restore state: "), message
    assert any(w in message for w in words), f"{message!r} names none of {words}"
    return message


def test_header_layout(blob: bytes) -> None:
    magic, version, length, _checksum = struct.unpack("<4sHQQ", blob[:HEADER])
    assert magic == b"RLPF"
    assert version == rlpf.FORMAT_VERSION
    assert length == len(blob) - HEADER


def test_every_truncation_is_refused(blob: bytes) -> None:
    for n in range(len(blob)):
        _refused(blob[:n], "truncated", "magic")


def test_trailing_bytes_are_refused(blob: bytes) -> None:
    _refused(blob + b"\x00", "trailing")


def test_every_bit_flip_is_refused_and_named(blob: bytes) -> None:
    where = {
        range(0, 4): ("magic",),
        range(4, 6): ("version",),
        range(6, 14): ("truncated", "trailing"),
    }
    rng = np.random.default_rng(0)
    positions = list(range(HEADER)) + sorted(rng.choice(range(HEADER, len(blob)), 200).tolist())
    for at in positions:
        for bit in (0, 7):
            damaged = bytearray(blob)
            damaged[at] ^= 1 << bit
            words = next((w for r, w in where.items() if at in r), ("checksum",))
            _refused(bytes(damaged), *words)


def test_wrong_versions_are_refused_by_name(blob: bytes) -> None:
    for version, word in [(rlpf.FORMAT_VERSION + 1, "newer"), (999, "newer"), (0, "older")]:
        damaged = blob[:4] + struct.pack("<H", version) + blob[6:]
        _refused(damaged, word)


@pytest.mark.parametrize(
    "data",
    [
        b"",
        b"RLP",
        b"PK\x03\x04 a zip file",
        b"\x89PNG\r\n\x1a\n",
        pickle.dumps({"theta": [1.0]}),
        json.dumps({"bounds": [[0, 1]]}).encode(),
        bytes(range(256)) * 4,
    ],
    ids=["empty", "short", "zip", "png", "pickle", "json", "noise"],
)
def test_foreign_bytes_are_refused(data: bytes) -> None:
    _refused(data, "magic")


def test_a_damaged_file_is_refused_and_a_missing_one_is_an_os_error(
    blob: bytes, tmp_path: Path
) -> None:
    path = tmp_path / "damaged.ckpt"
    path.write_bytes(blob[: len(blob) // 2])
    with pytest.raises(ValueError, match="truncated"):
        rlpf.RLPF.load(path)
    with pytest.raises(OSError):
        rlpf.RLPF.load(tmp_path / "missing.ckpt")


def test_a_damaged_pickle_is_refused(blob: bytes) -> None:
    opt = rlpf.RLPF.from_bytes(blob)
    data = pickle.dumps(opt)
    i = data.index(blob[HEADER : HEADER + 16])  # the payload, inside the pickle
    damaged = bytearray(data)
    damaged[i + 3] ^= 0x40
    with pytest.raises(ValueError, match="checksum"):
        pickle.loads(bytes(damaged))


def test_this_versions_fixture_is_read_exactly() -> None:
    path = FIXTURES / f"checkpoint-v{rlpf.FORMAT_VERSION}.bin"
    facts = dict(
        line.split(" = ", 1)
        for line in (path.with_suffix(".txt")).read_text().splitlines()
        if " = " in line
    )
    for opt in (rlpf.RLPF.from_bytes(path.read_bytes()), rlpf.RLPF.load(path)):
        assert len(opt) == int(facts["particles"])
        assert opt.trials == int(facts["trials"])
        assert opt.resamplings == int(facts["resamplings"])
        best = opt.best
        assert best is not None
        bits = [f"{struct.unpack('<Q', struct.pack('<d', x))[0]:016x}" for x in best[0]]
        assert " ".join(bits) == facts["best_theta"]
        assert opt.to_bytes() == path.read_bytes()
        t = opt.ask(5)
        assert np.all((t >= opt.bounds[:, 0]) & (t <= opt.bounds[:, 1]))


def test_older_fixtures_are_refused_by_version() -> None:
    older = [
        p
        for p in FIXTURES.glob("checkpoint-v*.bin")
        if p.stem != f"checkpoint-v{rlpf.FORMAT_VERSION}" and not p.stem.endswith("-f32")
    ]
    assert older, "the fixture of at least one older version is kept"
    for path in older:
        with pytest.raises(ValueError, match="older format version"):
            rlpf.RLPF.load(path)


def test_f32_fixtures_are_refused_by_float_width() -> None:
    # Checkpoints of a core built with the feature f32 (magic RLPS), whatever
    # their version: the binding's core is f64.
    f32 = sorted(FIXTURES.glob("checkpoint-v*-f32.bin"))
    assert f32, "the f32 fixtures are kept"
    for path in f32:
        with pytest.raises(ValueError, match="of an f32 build"):
            rlpf.RLPF.load(path)
