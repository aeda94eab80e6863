"""The one table of devices: every consumer reads it, docs/bridge.md shows it, and the
worked example of a new device in docs/bridge.md works as written."""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

from lucy_live.bridge import registry
from lucy_live.bridge.readers import StrainReader
from lucy_live.bridge.samples import (
    NEED_MORE,
    NOT_A_RECORD,
    ParserStats,
    ResyncingParser,
    StrainRecord,
)
from lucy_live.bridge.updates import CycleEnd, StrainUpdate
from lucy_live.common import urls

REPO = Path(__file__).resolve().parents[2]


def test_docs_carry_the_registry_table():
    text = (REPO / "docs" / "bridge.md").read_text(encoding="utf-8")
    found = re.search(
        r"<!-- registry.url_table\(\) begin -->\n(.*?)\n<!-- registry.url_table\(\) end -->",
        text,
        re.S,
    )
    assert found is not None, "docs/bridge.md lost its registry table markers"
    assert found.group(1) == registry.url_table(), "paste registry.url_table() into the doc"


def test_every_scheme_is_in_the_forms_and_every_emulator_has_a_name():
    for spec in registry.DEVICES:
        assert spec.short_form in registry.FORMS
        assert spec.url_form.startswith(f"{spec.scheme}://")
    assert registry.EMULATED_DEVICES == [
        "adc",
        "fastrak",
        "flock",
        "freed",
        "glove5dt",
        "liberty",
        "vmc",
    ]
    assert registry.emulator_spec("freed", over_udp=True).scheme == "freed+udp"
    assert registry.emulator_spec("freed", over_udp=False).scheme == "freed"
    assert registry.emulator_spec("vmc", over_udp=False) is None


def _kind_comparisons(source: str) -> list[int]:
    """Lines of ``source`` that compare a name or attribute called ``kind`` (``==``,
    ``!=``, ``in``, ``not in``, ``is``): a device's behaviour belongs to its registration."""
    return [
        node.lineno
        for node in ast.walk(ast.parse(source))
        if isinstance(node, ast.Compare)
        and any(
            (isinstance(x, ast.Attribute) and x.attr == "kind")
            or (isinstance(x, ast.Name) and x.id == "kind")
            for x in [node.left, *node.comparators]
        )
    ]


def test_the_kind_check_finds_every_comparison():
    code = "a = kind == 'x'\nb = r.kind not in ('y',)\nc = 'z' != self.kind\nd = kind"
    assert _kind_comparisons(code) == [1, 2, 3]


def test_no_kind_string_is_compared_in_the_bridge():
    offenders = [
        f"{path.relative_to(REPO)}:{number}"
        for path in sorted((REPO / "bridge").rglob("*.py"))
        for number in _kind_comparisons(path.read_text(encoding="utf-8"))
    ]
    assert offenders == []


# The worked example of docs/bridge.md "Adding a device", as written there.
class BendParser(ResyncingParser):
    record_start = 0xA5

    def __init__(self) -> None:
        self.stats = ParserStats()
        self._buffer = bytearray()

    def _read_record(self, buffer, start, end):
        if end - start < 3:
            return NEED_MORE
        if (buffer[start] + buffer[start + 1]) & 0xFF != buffer[start + 2]:
            return NOT_A_RECORD
        record = self._admit(StrainRecord((buffer[start + 1] / 255.0,)))
        return NOT_A_RECORD if record is None else (record, 3)


class BendReader(StrainReader):  # yields StrainUpdate and CycleEnd per record
    default_baud = 9600
    default_strain_slots = (0,)

    def __init__(self, url, spec) -> None:
        super().__init__(url, spec)
        url.check_known({"baud"}, self.URL_FORM)
        self.parser = BendParser()


@pytest.fixture
def bend_registered(monkeypatch):
    spec = registry.DeviceSpec("bend", BendReader, BendParser, "bend://DEVICE?baud=9600")
    monkeypatch.setitem(registry.BY_SCHEME, "bend", spec)
    return spec


def test_a_new_device_is_one_registration(bend_registered):
    from lucy_live.bridge import config

    reader = registry.make_reader("bend:///dev/ttyUSB3")
    assert reader.baud == 9600 and reader.spec is bend_registered
    with pytest.raises(urls.UrlError, match=r"bend://DEVICE\?baud=9600"):
        registry.make_reader("bend:///dev/ttyUSB3?rate=2")
    records = reader.parser.feed(b"\x00\xa5\x80\x25\xa5\x40\xe5")
    assert [r.values for r in records] == [(128 / 255.0,), (64 / 255.0,)]
    assert reader.parser.stats.errors == 1 and reader.parser.stats.bytes_skipped == 1
    updates = reader.updates(records, {})
    assert [type(u) for u in updates] == [StrainUpdate, CycleEnd, StrainUpdate, CycleEnd]
    studio = config.single_source("bend:///dev/ttyUSB3")
    assert studio.devices[0].strain == [0]
