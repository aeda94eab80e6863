"""Shared checks for the bridge tests: the resynchronisation property every parser keeps."""

from __future__ import annotations

import sys
from collections.abc import Callable, Sequence
from pathlib import Path

import pytest

# pytest puts tests/ on sys.path, where tests/bridge (no __init__.py) would shadow the real
# bridge package as a namespace package; the repository root on sys.path lets the regular
# package win (regular packages beat namespace portions wherever they sit on the path).
REPO = Path(__file__).resolve().parents[2]
if str(REPO) not in sys.path:
    sys.path.append(str(REPO))


def split_at(data: bytes, cuts: Sequence[int]) -> list[bytes]:
    """``data`` cut into chunks at the given offsets (as reads off a port would arrive)."""
    points = sorted({min(max(c, 0), len(data)) for c in cuts})
    chunks, last = [], 0
    for point in [*points, len(data)]:
        chunks.append(data[last:point])
        last = point
    return chunks


def resync_check(
    make_parser: Callable[[], object],
    records: Sequence[bytes],
    expected: Sequence[object],
    garbage: bytes,
    garbage_after: int,
    cuts: Sequence[int],
    same: Callable[[object, object], bool],
) -> object:
    """Feed ``records`` with ``garbage`` inserted after record ``garbage_after`` (in
    arbitrary chunks) and check the parser's promise: nothing raises, every record before
    the garbage comes out, and every record from the second one after the garbage comes out
    (the first one may be eaten by a false start inside the garbage). Returns the parser.
    """
    parser = make_parser()
    stream = (
        b"".join(records[: garbage_after + 1]) + garbage + b"".join(records[garbage_after + 1 :])
    )
    out = []
    for chunk in split_at(stream, cuts):
        out.extend(parser.feed(chunk))
    before = list(expected[: garbage_after + 1])
    after = list(expected[garbage_after + 2 :])
    assert len(out) >= len(before) + len(after)
    for got, want in zip(out, before, strict=False):
        assert same(got, want), (got, want)
    if after:
        tail = out[-len(after) :]
        for got, want in zip(tail, after, strict=True):
            assert same(got, want), (got, want)
    return parser


@pytest.fixture(scope="session")
def check_resync():
    return resync_check


@pytest.fixture(scope="session")
def chunked():
    return split_at
