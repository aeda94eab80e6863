"""Reading bridge take files into arrays for the bake (real take files, no Blender)."""

from __future__ import annotations

import numpy as np
import pytest

from lucy_live.addon.take_io import Cast, CastError, load_take
from lucy_live.common import take, wire  # the add-on's own copy of the bridge modules
from lucy_live.common.timecode import Rate, Timecode

from ..cast_takes import cast_entry, still, write_cast_take
from ..wire_v1 import encode_v1


def _frame(i: int, camera: bool) -> wire.Frame:
    frame = wire.Frame(sequence=i, capture_time_ns=5_000_000_000 + i * 8_333_333)
    frame.positions[:, 0] = i * 0.01
    frame.status[:] = wire.STATUS_OK
    frame.status[2] = wire.STATUS_LOST if i == 3 else wire.STATUS_OK
    frame.strain = np.full(9, 0.5, dtype=np.float32)
    frame.strain_status = wire.STATUS_OK
    if camera:
        frame.camera = wire.CameraState(pan=float(i), position=(1.0, 2.0, 3.0), zoom=100, focus=200)
    return frame


def _write(path, count: int, camera: bool = True) -> None:
    with take.TakeWriter(path, {"studio": {"name": "test"}}) as writer:
        for i in range(count):
            writer.append_frame(wire.encode(_frame(i, camera)))


def test_take_to_arrays(tmp_path):
    path = tmp_path / "clip.take"
    _write(path, 10)
    arrays = load_take(path)
    assert arrays.positions.shape == (10, 7, 3)
    assert np.allclose(arrays.times_s, np.arange(10) * 8_333_333 / 1e9)
    assert np.allclose(arrays.positions[:, 0, 0], np.arange(10) * 0.01, atol=1e-6)
    assert not arrays.valid[3, 2] and arrays.valid[4, 2]
    assert arrays.strain.shape == (10, 9)
    assert arrays.camera[:, 0].tolist() == list(range(10))
    assert arrays.camera_valid.all()
    assert arrays.header["studio"] == {"name": "test"}
    assert "10 frames" in arrays.describe()


def test_frames_recorded_out_of_capture_order_come_back_in_it(tmp_path):
    """A datagram that arrived late is recorded after later frames; the arrays are in
    capture order, every column moved with its frame."""
    path = tmp_path / "late.take"
    recorded = [0, 1, 4, 2, 3, 5, 6]
    with take.TakeWriter(path, {}) as writer:
        for i in recorded:
            writer.append_frame(wire.encode(_frame(i, camera=True)))
    arrays = load_take(path)
    assert np.allclose(arrays.times_s, np.arange(7) * 8_333_333 / 1e9)
    assert np.allclose(arrays.positions[:, 0, 0], np.arange(7) * 0.01, atol=1e-6)
    assert arrays.camera[:, 0].tolist() == list(range(7))
    assert not arrays.valid[3, 2] and arrays.valid[4, 2]  # frame 3's lost point moved too


def test_crash_cut_take_keeps_every_complete_frame(tmp_path):
    path = tmp_path / "cut.take"
    _write(path, 20, camera=False)
    data = path.read_bytes()
    path.write_bytes(data[:-7])  # the recorder died mid-record
    arrays = load_take(path)
    assert len(arrays.times_s) == 19 and arrays.camera is None
    assert "torn last record" in arrays.describe()


def test_a_take_without_frames_is_refused(tmp_path):
    path = tmp_path / "empty.take"
    _write(path, 1)
    with pytest.raises(take.TakeError, match="needs 2"):
        load_take(path)


def test_frames_carrying_non_finite_values_are_refused_as_bad_frames(tmp_path):
    # A take written before the encoder refused NaN (or damaged on disk with a CRC that
    # still matches) must not hand NaN to the bake.
    import struct
    import zlib

    path = tmp_path / "nan.take"
    with take.TakeWriter(path, {"studio": {"name": "test"}}) as writer:
        for i in range(6):
            datagram = bytearray(wire.encode(_frame(i, camera=False)))
            if i % 2:
                struct.pack_into("<f", datagram, wire.HEADER.size + 4, float("nan"))
                datagram[-4:] = struct.pack("<I", zlib.crc32(bytes(datagram[:-4])))
            writer.append_frame(bytes(datagram))
    arrays = load_take(path)
    assert len(arrays.times_s) == 3 and arrays.report.bad_frames == 3
    assert np.isfinite(arrays.positions).all()


def _timed(i: int) -> wire.Frame:
    """Frame ``i`` at 120 Hz with its studio time, its 29.97 DF timecode and performer 2."""
    frame = _frame(i, camera=True)
    frame.studio_time_ns = 1_798_243_200_000_000_000 + i * 8_333_333
    frame.timecode = Timecode.parse("09:59:59;29", Rate.FPS_29_97_DF) + i // 4
    frame.performer = 2
    return frame


def test_v2_columns_come_with_the_take_in_capture_order(tmp_path):
    path = tmp_path / "timed.take"
    recorded = [0, 1, 5, 2, 3, 4, 6, 7]  # one late datagram
    with take.TakeWriter(path, {}) as writer:
        for i in recorded:
            writer.append_frame(wire.encode(_timed(i)))
    arrays = load_take(path)
    assert arrays.studio_time_ns.tolist() == [_timed(i).studio_time_ns for i in range(8)]
    assert [str(arrays.timecode(k)) for k in (0, 3, 4, 7)] == [
        "09:59:59;29",
        "09:59:59;29",
        "10:00:00;00",
        "10:00:00;00",
    ]
    assert set(arrays.timecode_rate.tolist()) == {wire.RATE_CODES[Rate.FPS_29_97_DF]}
    assert arrays.performer.tolist() == [2] * 8


def test_a_take_recorded_before_v2_loads_as_it_did(tmp_path):
    """v1 datagrams, packed by hand from the v1 table: the same arrays as the v2 take of
    the same frames, and the new columns say "none" and performer 0."""
    old, new = tmp_path / "v1.take", tmp_path / "v2.take"
    for path, encode in ((old, encode_v1), (new, wire.encode)):
        with take.TakeWriter(path, {"studio": {"name": "test"}}) as writer:
            for i in range(10):
                writer.append_frame(encode(_frame(i, camera=True)))
    v1, v2 = load_take(old), load_take(new)
    assert all(d[4] == 1 for d in take.load(old).datagrams)
    assert v1.report.bad_frames == 0 and "10 frames" in v1.describe()
    for name in ("times_s", "positions", "orientations", "valid", "strain", "camera"):
        assert np.array_equal(getattr(v1, name), getattr(v2, name)), name
    assert v1.start_ns == v2.start_ns
    assert (v1.studio_time_ns == wire.STUDIO_TIME_NONE).all()
    assert (v1.timecode_rate == 0).all() and (v1.timecode_frame == 0).all()
    assert (v1.performer == 0).all() and v1.timecode(0) is None


# -- several performers: the cast and one performer's frames ------------------------------

ANNA = {"format": "lucy-live.performer-profile", "name": "anna"}  # opaque to take_io
BEN = {"format": "lucy-live.performer-profile", "name": "ben"}


def _cast_header(**extra) -> dict:
    header = {
        "cast": [
            cast_entry(0, "anna", ["flock", "strain"], None),
            cast_entry(1, "ben", ["sim-ben"], BEN),
        ],
        "performers": {"flock": ANNA, "strain": None, "sim-ben": BEN},
    }
    header.update(extra)
    return header


def _two_performers(path, cycles=12, stray=None, header=None, encode=None) -> int:
    performances = [still(0, cycles, 1.0), still(1, cycles, -1.0)]
    return write_cast_take(
        path,
        take,
        wire,
        performances,
        _cast_header() if header is None else header,
        timecode_of=lambda k: Timecode(90_000 + k // 2, Rate.FPS_30),
        stray=stray,
        encode=encode,
    )


def test_the_cast_is_read_from_the_header_in_id_order(tmp_path):
    path = tmp_path / "cast.take"
    header = _cast_header()
    header["cast"].reverse()  # entries out of order: read in id order all the same
    _two_performers(path, header=header)
    cast = load_take(path).cast
    assert cast.declared and cast.ids == (0, 1)
    anna, ben = cast.members
    assert (anna.name, anna.devices, ben.name, ben.devices) == (
        "anna",
        ("flock", "strain"),
        "ben",
        ("sim-ben",),
    )
    assert ben.profile == BEN and ben.profile_field == "header 'cast'[0] 'profile'"
    # anna's cast entry has no profile: her devices' calibration in "performers" serves
    assert anna.profile == ANNA and anna.profile_field == "header performer 'flock'"
    assert cast.describe() == "performers 0 ('anna'), 1 ('ben')"
    assert Cast.from_header(header, path) == cast


def test_one_performers_frames_of_an_interleaved_take(tmp_path):
    """Two frames a cycle with the same capture time: each performer's frames alone, in
    capture order, every column with its frame; None keeps them all."""
    path = tmp_path / "two.take"
    assert _two_performers(path) == 24
    whole = load_take(path)
    assert len(whole.times_s) == 24 and whole.performer.tolist() == [0, 1] * 12
    for performer, x in ((0, 1.0), (1, -1.0)):
        arrays = load_take(path, performer=performer)
        assert arrays.performer_id == performer and arrays.member.id == performer
        assert (arrays.performer == performer).all()
        assert np.allclose(arrays.times_s, np.arange(12) / 60.0)
        assert np.allclose(arrays.positions[..., 0], x)
        assert np.allclose(arrays.positions[:, 0, 2], np.arange(12) * 0.001, atol=1e-6)
        assert arrays.camera[:, 6].tolist() == [1000 + k for k in range(12)]
        assert [arrays.timecode(k).frame for k in range(12)] == [90_000 + k // 2 for k in range(12)]
        assert arrays.report.frames == 12 and arrays.unknown_performers == {}
        assert "12 frames of performer" in arrays.describe()
        assert arrays.start_ns == whole.start_ns


def test_one_performers_frames_in_capture_order_when_recorded_out_of_it(tmp_path):
    path = tmp_path / "late.take"
    _two_performers(path)
    datagrams = take.load(path).datagrams
    late = [datagrams[i] for i in (0, 1, 2, 3, 6, 7, 4, 5, *range(8, 24))]
    with take.TakeWriter(tmp_path / "late2.take", _cast_header()) as writer:
        for datagram in late:
            writer.append_frame(datagram)
    arrays = load_take(tmp_path / "late2.take", performer=1)
    assert np.allclose(arrays.times_s, np.arange(12) / 60.0)
    assert np.allclose(arrays.positions[:, 0, 2], np.arange(12) * 0.001, atol=1e-6)
    assert np.allclose(arrays.positions[..., 0], -1.0)


def test_frames_of_performer_ids_not_in_the_cast_are_counted_and_never_kept(tmp_path):
    path = tmp_path / "stray.take"
    _two_performers(path, stray={2: 7, 5: 7, 9: 200})
    for performer in (0, 1):
        arrays = load_take(path, performer=performer)
        assert len(arrays.times_s) == 12 and (arrays.performer == performer).all()
        assert arrays.unknown_performers == {7: 2, 200: 1}
        assert "3 frames of unknown performer ids {7, 200} skipped" in arrays.describe()
    whole = load_take(path)  # every frame: the strays are counted, not skipped
    assert len(whole.times_s) == 27 and whole.unknown_performers == {7: 2, 200: 1}
    assert "skipped" not in whole.describe()


def test_a_performer_the_cast_lacks_is_refused_naming_the_ids_it_has(tmp_path):
    path = tmp_path / "cast.take"
    _two_performers(path, stray={3: 5, 4: 5})
    with pytest.raises(CastError) as error:
        load_take(path, performer=5)  # it has frames, but no cast entry: never baked
    message = str(error.value)
    assert str(path) in message and "performer 5 is not in the take's cast" in message
    assert "performers 0 ('anna'), 1 ('ben')" in message
    assert isinstance(error.value, take.TakeError)


def test_a_take_without_a_cast_is_one_performer_id_0(tmp_path):
    """Recorded before the cast: performer 0, named "performer", its profile the first
    calibration in "performers"; frames of any other id are unknown."""
    path = tmp_path / "old.take"
    # (a take's header is written with its keys sorted: "first" is in that order)
    header = {"performers": {"a-flock": None, "b-sim": BEN, "c-other": ANNA}}
    _two_performers(path, header=header)
    arrays = load_take(path, performer=0)
    cast = arrays.cast
    assert not cast.declared and cast.ids == (0,)
    member = cast.members[0]
    assert (member.name, member.profile, member.profile_field) == (
        "performer",
        BEN,
        "header performer 'b-sim'",
    )
    assert len(arrays.times_s) == 12 and arrays.unknown_performers == {1: 12}
    assert "12 frames of unknown performer ids {1} skipped" in arrays.describe()
    with pytest.raises(CastError, match=r"performer 1 is not .* performer 0 \('performer'\)"):
        load_take(path, performer=1)
    bare = tmp_path / "bare.take"
    _write(bare, 4)
    assert load_take(bare, performer=0).cast.members[0].profile is None


def test_a_v1_take_is_performer_0_throughout(tmp_path):
    path = tmp_path / "v1.take"
    _two_performers(path, header={"performers": {"sim": ANNA}}, encode=encode_v1)
    # v1 has no performer ids: both performances' frames are performer 0's
    arrays = load_take(path, performer=0)
    assert len(arrays.times_s) == 24 and arrays.unknown_performers == {}
    assert arrays.member.profile == ANNA and arrays.timecode(0) is None
    with pytest.raises(CastError, match="performer 1 is not"):
        load_take(path, performer=1)


def test_too_few_frames_of_the_performer_says_whose(tmp_path):
    path = tmp_path / "short.take"
    _two_performers(path, cycles=1)
    with pytest.raises(take.TakeError, match=r"1 complete frame.*of performer 1; a bake needs 2"):
        load_take(path, performer=1)


@pytest.mark.parametrize(
    ("cast", "field"),
    [
        ({"id": 0}, r"header 'cast' is \{'id': 0\}; expected \"cast\": a list"),
        ([], r"header 'cast' is \[\]; expected"),
        (["anna"], r"header 'cast'\[0\] is 'anna'; expected an object"),
        ([{"id": "0", "name": "anna"}], r"'cast'\[0\] 'id' is '0'; expected an int 0..254"),
        ([{"id": True, "name": "anna"}], r"'cast'\[0\] 'id' is True; expected an int"),
        ([{"id": 255, "name": "anna"}], r"'cast'\[0\] 'id' is 255; expected an int 0..254"),
        ([{"id": 0, "name": "a"}, {"id": 1}], r"'cast'\[1\] 'name' is None; expected"),
        ([{"id": 0, "name": " "}], r"'cast'\[0\] 'name' is ' '; expected"),
        ([{"id": 0, "name": "a", "devices": "flock"}], r"'devices' is 'flock'; expected a list"),
        ([{"id": 0, "name": "a", "profile": [1]}], r"'profile' is list; expected a performer"),
        (
            [{"id": 1, "name": "a"}, {"id": 1, "name": "b"}],
            r"performer id\(s\) \[1\] more than once",
        ),
    ],
)
def test_a_malformed_cast_is_refused_naming_the_take_and_the_field(tmp_path, cast, field):
    path = tmp_path / "bad.take"
    _two_performers(path, header={"cast": cast})
    with pytest.raises(CastError, match=field) as error:
        load_take(path)
    assert str(error.value).startswith(f"{path}: header 'cast'")
