"""Studio config: the examples load, and every mistake is refused naming file, key and form."""

from __future__ import annotations

from pathlib import Path

import pytest

from lucy_live.bridge import config
from lucy_live.common.body import BODY_POINTS
from lucy_live.common.timecode import Rate

STUDIOS = Path(__file__).resolve().parents[2] / "bridge" / "studios"

GOOD = """
[output]
port = 50000
[[device]]
name = "a"
url = "fastrak:///dev/ttyUSB0?baud=115200&format=binary&stations=1,2"
points = { 1 = "waist", 2 = "head" }
transmitter = { position = [0, 0, 100], euler_deg = [0, 0, 180], units = "cm" }
"""


def test_the_embedded_studio_loads():
    studio = config.load(STUDIOS / "emulated.toml")
    assert [d.name for d in studio.devices] == ["flock", "strain", "camera"]
    assert studio.address == "127.0.0.1" and not studio.multicast
    flock = studio.devices[0]
    assert sorted(flock.points.values()) == list(range(7))
    assert flock.emulate["device"] == "flock" and flock.emulate["link"].endswith("flock")
    assert studio.devices[2].emulate["to"] == "127.0.0.1:40000"


def test_good_config_with_placement_in_centimetres_and_euler():
    studio = config.loads(GOOD, "good.toml")
    device = studio.devices[0]
    assert device.points == {"1": 0, "2": 2}
    assert device.placement.position == pytest.approx((0.0, 0.0, 1.0))
    # Roll 180 degrees about X: device Z down becomes studio Z up.
    position, _ = device.placement.to_studio((0.0, 0.0, -0.5), None)
    assert position == pytest.approx((0.0, 0.0, 1.5))
    assert studio.port == 50000 and studio.address == "127.0.0.1"


def test_multicast_output():
    studio = config.loads(GOOD.replace("port = 50000", 'address = "239.255.76.67"'))
    assert studio.multicast


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (
            ("port = 50000", "port = 70000"),
            r"bad\.toml: output\.port: 70000 is out of range "
            r"\(expected a UDP port 1\.\.65534 \(status goes to port \+ 1\)\)",
        ),
        (
            # The status datagram goes to port + 1: 65535 would make it 65536.
            ("port = 50000", "port = 65535"),
            r"output\.port: 65535 is out of range \(expected a UDP port 1\.\.65534",
        ),
        (("port = 50000", 'address = "localhost"'), r"output\.address: 'localhost' is not an IP"),
        (("port = 50000", "colour = 1"), r"output\.colour: unknown key"),
        (
            ('"waist"', '"pelvis"'),
            r"device\[0\]\.points\.1: 'pelvis' is not a body point "
            r"\(expected one of waist, neck",
        ),
        (("2 = ", "5 = "), r"device\[0\]\.points\.5: station 5 is not read by the url"),
        (("fastrak://", "fastrack://"), r"device\[0\]\.url: .*unknown scheme 'fastrack'"),
        (
            ("baud=115200", "baud=fast"),
            r"device\[0\]\.url: .*baud='fast' is not a number "
            r"\(expected fastrak://DEVICE\?baud=115200",
        ),
        (("format=binary", "format=hex"), r"format='hex' is not one of binary, ascii"),
        (('units = "cm"', 'units = "furlong"'), r"device\[0\]\.transmitter\.units: 'furlong'"),
        (("[0, 0, 100]", "[0, 100]"), r"device\[0\]\.transmitter\.position: \[0, 100\] is not 3"),
        (('name = "a"', 'name = "a"\nspeed = 3'), r"device\[0\]\.speed: unknown key"),
        (("points = {", "pts = {"), r"device\[0\]\.pts: unknown key"),
        (("[output]", "[outptu]"), r"outptu: unknown table"),
        (("stations=1,2", "stations=1,9"), r"stations='1,9' must be 1\.\.4"),
    ],
)
def test_mistakes_name_file_key_and_expected_form(change, message):
    with pytest.raises(config.ConfigError, match=message):
        config.loads(GOOD.replace(*change), "bad.toml")


def test_missing_points_and_duplicate_points_and_names():
    with pytest.raises(config.ConfigError, match=r"points: missing"):
        config.loads('[[device]]\nurl = "flock:///dev/ttyS0?birds=2"\n')
    twice = GOOD + (
        '[[device]]\nname = "b"\nurl = "fastrak:///dev/ttyUSB1"\npoints = { 1 = "head" }\n'
    )
    with pytest.raises(config.ConfigError, match=r"head is also carried by 'a'"):
        config.loads(twice)
    same_name = GOOD + '[[device]]\nname = "a"\nurl = "adc:///dev/ttyACM0"\n'
    with pytest.raises(config.ConfigError, match=r"device\[1\]\.name: 'a' is used twice"):
        config.loads(same_name)


def test_not_toml_and_missing_file(tmp_path):
    with pytest.raises(config.ConfigError, match=r"x\.toml: not valid TOML"):
        config.loads("[output\n", "x.toml")
    with pytest.raises(config.ConfigError, match=r"nothing\.toml: no such TOML studio config"):
        config.load(tmp_path / "nothing.toml")
    with pytest.raises(config.ConfigError, match=r"device: no devices"):
        config.loads("[output]\nport = 1000\n")


def test_udp_and_virtual_sources_and_strain_slots():
    studio = config.loads(
        '[[device]]\nurl = "freed+udp://0.0.0.0:40000"\n'
        '[[device]]\nurl = "sim://clap?speed=max"\n'
        '[[device]]\nurl = "glove5dt:///dev/ttyUSB2"\nstrain = [0, 1, 2, 3, 3]\n'
    )
    assert [d.reader.kind for d in studio.devices] == ["camera", "performer", "strain"]
    assert studio.devices[2].strain == [0, 1, 2, 3, 3]
    with pytest.raises(config.ConfigError, match=r"strain: \[0, 12\] is not a list of slots"):
        config.loads('[[device]]\nurl = "adc:///dev/ttyUSB2?channels=2"\nstrain = [0, 12]\n')
    with pytest.raises(config.ConfigError, match=r"freed\+udp://HOST:PORT"):
        config.loads('[[device]]\nurl = "freed+udp://0.0.0.0"\n')


def test_single_source_studio_for_record():
    studio = config.single_source("fastrak:///dev/ttyUSB0?stations=1,2,3")
    assert [BODY_POINTS[p] for p in studio.devices[0].points.values()] == [
        "waist",
        "neck",
        "head",
    ]


def test_two_devices_on_one_udp_port_are_refused():
    text = """
[[device]]
name = "camera"
url = "freed+udp://0.0.0.0:40000"
[[device]]
name = "camera2"
url = "freed+udp://127.0.0.1:40000"
"""
    with pytest.raises(
        config.ConfigError,
        match=r"device\[1\]\.url: UDP port 40000 is already "
        r"taken by device 'camera'",
    ):
        config.loads(text)


def test_a_device_listening_on_the_bridge_s_own_status_port_is_refused():
    text = """
[output]
port = 47474
[[device]]
name = "camera"
url = "freed+udp://127.0.0.1:47475"
"""
    with pytest.raises(config.ConfigError, match=r"47475 is already taken by output\.port \+ 1"):
        config.loads(text)


def _with_timecode(table: str, output: str = "port = 50000") -> str:
    return GOOD.replace("port = 50000", output) + "[timecode]\n" + table


def test_the_timecode_table_free_run_from_a_drop_frame_start():
    studio = config.loads(
        _with_timecode('rate = "29.97df"\nsource = "free-run"\nstart = "01:00:00;00"'), "s.toml"
    )
    clock = studio.timecode
    assert (clock.rate, clock.source, str(clock.start)) == (
        Rate.FPS_29_97_DF,
        "free-run",
        "01:00:00;00",
    )
    # A bare 29.97 (or a TOML number) takes drop-frame from the start's ';'.
    bare = config.loads(
        _with_timecode('rate = 29.97\nsource = "free-run"\nstart = "01:00:00;00"'), "s.toml"
    )
    assert bare.timecode.rate is Rate.FPS_29_97_DF
    assert config.loads(_with_timecode("rate = 25"), "s.toml").timecode.rate is Rate.FPS_25


@pytest.mark.parametrize(
    ("output", "rate"),
    [("rate_hz = 25", Rate.FPS_25), ("rate_hz = 59.94", Rate.FPS_59_94_NDF), ("", Rate.FPS_30)],
)
def test_without_a_timecode_table_the_rate_follows_the_frame_rate_else_30(output, rate):
    studio = config.loads(GOOD.replace("port = 50000", output), "s.toml")
    assert (studio.timecode.rate, studio.timecode.source) == (rate, "time-of-day")
    assert studio.timecode.start is None


@pytest.mark.parametrize(
    ("table", "message"),
    [
        (
            'rate = "28"',
            r"s\.toml: timecode\.rate: '28' is not a timecode rate \(expected 23\.976, 24, 25, "
            r"29\.97df, 29\.97ndf",
        ),
        (
            'rate = "29.97df"\nsource = "free-run"\nstart = "00:01:00;00"',
            r"s\.toml: timecode\.start: timecode 00:01:00;00 does not exist at 29\.97df: "
            r"drop-frame skips frames ;00\.\.;01 .*starts at 00:01:00;02",
        ),
        (
            'source = "free-run"\nstart = "24:00:00:00"',
            r"s\.toml: timecode\.start: timecode 24:00:00:00 at 30: hours HH 24 is out of range "
            r"\(expected HH 00\.\.23 in HH:MM:SS:FF\)",
        ),
        (
            'source = "free-run"\nstart = "1:00:00:00"',
            r"timecode\.start: '1:00:00:00' is not a timecode: expected HH:MM:SS:FF",
        ),
        (
            'rate = "25"\nsource = "free-run"\nstart = "10:00:00;00"',
            r"timecode\.start: timecode '10:00:00;00' has ';' \(drop-frame\) but 25 is non-drop",
        ),
        (
            'source = "genlock"',
            r"s\.toml: timecode\.source: 'genlock' is unknown "
            r"\(expected \"time-of-day\" or \"free-run\"\)",
        ),
        (
            'source = "free-run"',
            r"s\.toml: timecode\.start: missing: source = \"free-run\" counts from a start "
            r"\(expected start = \"00:00:00:00\" \(HH:MM:SS:FF",
        ),
        (
            'start = "10:00:00:00"',
            r"timecode\.start: '10:00:00:00' given with source = \"time-of-day\"",
        ),
        ('source = "free-run"\nstart = 36000', r"timecode\.start: 36000 is not text"),
        ("drop = true", r"s\.toml: timecode\.drop: unknown key \(expected rate, source, start\)"),
    ],
)
def test_timecode_mistakes_name_file_field_value_and_form(table, message):
    with pytest.raises(config.ConfigError, match=message):
        config.loads(_with_timecode(table), "s.toml")


# --- several performers: [[performer]] tables and the devices' performer key ------------

CAST = """
[output]
port = 50000
[[performer]]
name = "anna"
[[performer]]
name = "ben"
[[device]]
name = "flock"
url = "flock:///dev/ttyUSB0?birds=5"
points = { 1 = "waist", 2 = "neck", 3 = "head", 4 = "hand.L", 5 = "hand.R" }
[[device]]
name = "strain"
url = "adc:///dev/ttyACM0?channels=9"
[[device]]
name = "sim-ben"
url = "sim://clap?seed=2"
performer = "ben"
[[device]]
name = "camera"
url = "freed+udp://0.0.0.0:40000"
"""


def test_performers_take_ids_in_order_and_devices_default_to_the_first():
    studio = config.loads(CAST, "cast.toml")
    assert studio.performers == [
        config.PerformerConfig(0, "anna"),
        config.PerformerConfig(1, "ben"),
    ]
    assert {d.name: d.performer for d in studio.devices} == {
        "flock": 0,
        "strain": 0,  # no performer key: the first performer's
        "sim-ben": 1,
        "camera": None,  # the studio's, in every performer's frames
    }


def test_a_studio_without_performer_tables_has_one_performer_named_performer():
    studio = config.loads(GOOD)
    assert studio.performers == [config.PerformerConfig(0, "performer")]
    assert studio.devices[0].performer == 0
    # Its one performer may be named on a device, and a camera-only studio still loads.
    named = GOOD.replace('name = "a"', 'name = "a"\nperformer = "performer"')
    assert config.loads(named).devices[0].performer == 0
    assert (
        config.loads('[[device]]\nurl = "freed+udp://0.0.0.0:40000"\n').devices[0].performer is None
    )


def test_the_same_body_point_on_two_performers_is_fine_on_one_is_not():
    assert len(config.loads(CAST).devices) == 4  # anna's flock and ben's sim:// both have a head
    twice = CAST.replace('performer = "ben"\n', "")  # the sim:// performer is anna's too
    with pytest.raises(
        config.ConfigError,
        match=r"cast\.toml: device 'sim-ben' points: waist is also carried by 'flock' "
        r"\(performer 'anna'\) \(expected each body point of a performer on one device\)",
    ):
        config.loads(twice, "cast.toml")


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (
            ('performer = "ben"', 'performer = "bob"'),
            r"cast\.toml: device\[2\]\.performer: 'bob' is not a performer "
            r"\(expected one of 'anna', 'ben' \(the \[\[performer\]\] tables' names\)\)",
        ),
        (
            ('performer = "ben"', "performer = 1"),
            r"device\[2\]\.performer: 1 is not a performer \(expected one of 'anna', 'ben'",
        ),
        (
            ('name = "ben"', 'name = "anna"'),
            r"cast\.toml: performer\[1\]\.name: 'anna' is used twice "
            r"\(expected a unique name per performer\)",
        ),
        (
            ('name = "ben"', 'name = ""'),
            r"performer\[1\]\.name: '' is not a name "
            r"\(expected name = \"anna\" \(printable text\)\)",
        ),
        (
            ('name = "ben"', 'name = "ben"\nheight = 1.8'),
            r"cast\.toml: performer\[1\]\.height: unknown key \(expected name\)",
        ),
        (
            ('name = "camera"\nurl = "freed', 'name = "camera"\nperformer = "ben"\nurl = "freed'),
            r"cast\.toml: device\[3\]\.performer: the camera belongs to the studio, not to the "
            r"performer 'ben' \(expected no performer key on a camera device\)",
        ),
        (
            # ben's one device is strain only: no body.
            ('url = "sim://clap?seed=2"', 'url = "glove5dt:///dev/ttyUSB2"'),
            r"cast\.toml: performer\[1\]: 'ben' has no body source \(expected a \[\[device\]\] "
            r"with performer = \"ben\" carrying body points",
        ),
        (
            ('url = "sim://clap?seed=2"', 'url = "sim://clap?seed=2&speed=max"'),
            r"cast\.toml: device\[2\]\.url: sim://clap\?seed=2&speed=max: speed=max runs the "
            r"performance on its own clock, out of step with the other 1 performer\(s\) "
            r"\(expected speed=1 in a studio of several performers\)",
        ),
        (
            ('[[device]]\nname = "flock"', '[[device]]\nperformer = "ben"\nname = "flock"'),
            r"device 'sim-ben' points: waist is also carried by 'flock' \(performer 'ben'\)",
        ),
    ],
)
def test_cast_mistakes_name_file_key_and_expected_form(change, message):
    assert change[0] in CAST
    with pytest.raises(config.ConfigError, match=message):
        config.loads(CAST.replace(*change, 1), "cast.toml")


def test_performer_tables_of_the_wrong_shape_and_too_many():
    with pytest.raises(config.ConfigError, match=r"s\.toml: performer: is not a list of tables"):
        config.loads('performer = "anna"\n' + GOOD, "s.toml")
    with pytest.raises(config.ConfigError, match=r"s\.toml: performer\[0\]: is not a table"):
        config.loads('performer = ["anna"]\n' + GOOD, "s.toml")
    # 255 performers (ids 0..254) is the most: a device each.
    many = "".join(f'[[performer]]\nname = "p{i}"\n' for i in range(255))
    many += "".join(f'[[device]]\nurl = "sim://clap"\nperformer = "p{i}"\n' for i in range(255))
    assert len(config.loads(many).performers) == 255
    more = many + '[[performer]]\nname = "p255"\n'
    with pytest.raises(
        config.ConfigError,
        match=r"s\.toml: performer: 256 performers \(expected at most 255 \(ids 0\.\.254: 255 "
        r"is reserved on the wire\)\)",
    ):
        config.loads(more, "s.toml")
    # Unnamed tables are named by position, as unnamed devices are.
    unnamed = '[[performer]]\n[[performer]]\n[[device]]\nurl = "sim://clap"\n'
    unnamed += '[[device]]\nurl = "sim://clap"\nperformer = "performer1"\n'
    assert [p.name for p in config.loads(unnamed).performers] == ["performer0", "performer1"]


def test_several_sources_make_one_performer_each_and_a_camera_for_the_studio():
    studio = config.sources(["sim://clap?seed=1", "sim://camera?seed=3", "sim://step?seed=2"])
    assert [(d.name, d.performer) for d in studio.devices] == [
        ("sim0", 0),
        ("sim1", None),
        ("sim2", 1),
    ]
    assert [p.name for p in studio.performers] == ["performer0", "performer1"]
    assert (
        studio.source
        == "--source sim://clap?seed=1 --source sim://camera?seed=3 --source sim://step?seed=2"
    )
    # One source is the studio of one device, as before.
    one = config.sources(["sim://clap?seed=1"])
    assert [(d.name, d.performer) for d in one.devices] == [("sim", 0)]
    assert one.performers == [config.PerformerConfig(0, "performer")]
    with pytest.raises(config.ConfigError, match=r"device\[1\]\.url: .*speed=max"):
        config.sources(["sim://clap", "sim://clap?speed=max"])
