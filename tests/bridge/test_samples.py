"""The parser base's scan loop: a protocol gives only a record start and how to read one
record; finding, skipping, counting garbage and waiting for more bytes are the base's."""

from lucy_live.bridge.samples import (
    NEED_MORE,
    NOT_A_RECORD,
    ParserStats,
    ResyncingParser,
    StrainRecord,
)


class PairParser(ResyncingParser):
    """A toy protocol: b"AB", one value byte, then b"!" (anything else is no record)."""

    record_start = b"AB"

    def __init__(self) -> None:
        self.stats = ParserStats()
        self._buffer = bytearray()

    def _read_record(self, buffer, start, end):
        if end - start < 4:
            return NEED_MORE
        if buffer[start + 3] != ord("!"):
            return NOT_A_RECORD
        return StrainRecord((buffer[start + 2] / 255.0,)), 4


def test_a_run_of_garbage_is_one_error_and_every_byte_is_counted():
    parser = PairParser()
    out = parser.feed(b"xyzAB\x00!qqAB\xff!")
    assert [r.values for r in out] == [(0.0,), (1.0,)]
    assert (parser.stats.records, parser.stats.errors, parser.stats.bytes_skipped) == (2, 2, 5)
    assert parser.stats.bytes_seen == 13


def test_a_record_cut_across_reads_waits_for_its_bytes():
    parser = PairParser()
    assert parser.feed(b"AB\x10") == []
    assert [r.values for r in parser.feed(b"!")] == [(16 / 255.0,)]
    assert parser.stats.errors == 0


def test_the_first_byte_of_a_two_byte_start_is_kept_at_the_end():
    parser = PairParser()
    assert parser.feed(b"zzA") == []
    assert parser.stats.bytes_skipped == 2  # the "A" may begin "AB"
    assert len(parser.feed(b"B\x00!")) == 1


def test_a_start_that_is_not_a_record_drops_one_byte_and_hunts_on():
    parser = PairParser()
    out = parser.feed(b"AB\x00?AB\x01!")
    assert len(out) == 1 and parser.stats.errors == 1 and parser.stats.bytes_skipped == 4
