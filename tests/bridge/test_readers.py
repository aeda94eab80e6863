"""Readers by URL: every scheme's errors quote its form; set-up failures say what failed."""

from __future__ import annotations

import socket
import threading

import pytest

from lucy_live.bridge import readers, registry
from lucy_live.bridge.emulators.pty_link import PtyLink
from lucy_live.bridge.transports import TransportError
from lucy_live.common import urls


@pytest.mark.parametrize(
    ("url", "form"),
    [
        ("fastrak:///dev/x?baud=no", "fastrak://DEVICE?baud=115200&format=binary|ascii"),
        ("fastrak:///dev/x?list=2,99", "fastrak://DEVICE?"),
        ("fastrak:///dev/x?speed=1", "fastrak://DEVICE?"),
        ("liberty:///dev/x?model=isotrak", "liberty://DEVICE?"),
        ("flock:///dev/x?scale=48", "flock://DEVICE?baud=115200&birds=7&scale=36|72"),
        ("flock:///dev/x?birds=0", "flock://DEVICE?"),
        ("glove5dt:///dev/x?checksum=crc", "glove5dt://DEVICE?"),
        ("adc:///dev/x?channels=100", "adc://DEVICE?baud=115200&channels=9"),
        ("freed:///dev/x?camera=300", "freed://DEVICE?baud=38400"),
        ("freed+udp://127.0.0.1:99999", "freed+udp://HOST:PORT"),
        ("vmc+udp://127.0.0.1", "vmc+udp://HOST:PORT"),
        ("sim://camera?speed=2", "sim://camera?seed=N"),
    ],
)
def test_bad_urls_quote_their_form(url, form):
    with pytest.raises(urls.UrlError) as error:
        reader = registry.make_reader(url)
        reader.connect()  # sim:// checks its motion when it is opened
    assert form in str(error.value) and url.split("?")[0] in str(error.value)


def test_unknown_scheme_and_no_scheme():
    with pytest.raises(urls.UrlError, match="unknown scheme 'polhemus'"):
        registry.make_reader("polhemus:///dev/ttyUSB0")
    with pytest.raises(urls.UrlError, match="is not a device URL"):
        registry.make_reader("/dev/ttyUSB0")


def test_url_forms_from_the_issue_parse():
    for url in [
        "fastrak:///dev/ttyUSB0?baud=115200&format=binary&stations=1,2,3,4",
        "liberty:///dev/ttyUSB0?baud=115200",
        "flock:///dev/ttyUSB0?baud=115200&birds=7&scale=36",
        "glove5dt:///dev/ttyUSB1",
        "adc:///dev/ttyACM0?channels=9",
        "freed+udp://0.0.0.0:40000",
        "freed:///dev/ttyUSB2",
        "vmc+udp://127.0.0.1:39539",
        "sim://clap?height=1.7&seed=1&speed=max",
        "bvh://clip.bvh?scale=0.056444&speed=1",
    ]:
        assert registry.make_reader(url).url.text == url


def test_missing_serial_device_quotes_the_form():
    reader = registry.make_reader("fastrak:///dev/lucy-no-such-port?baud=115200")
    with pytest.raises(
        TransportError,
        match=r"cannot open /dev/lucy-no-such-port.*"
        r"expected fastrak://DEVICE",
    ):
        reader.connect()


def test_a_silent_port_is_not_taken_for_a_glove(tmp_path):
    link = PtyLink(tmp_path / "quiet")
    try:
        reader = registry.make_reader(f"glove5dt://{link.path}")
        with pytest.raises(readers.DeviceError, match=r"no reply to A \(init\) from the glove"):
            reader.connect()
    finally:
        link.close()


def test_a_wrong_answer_is_named(tmp_path):
    link = PtyLink(tmp_path / "odd")
    stop = threading.Event()

    def wrong_device():
        while not stop.is_set():
            if b"A" in link.read():
                link.write(b"\x42")
            stop.wait(0.01)

    thread = threading.Thread(target=wrong_device)
    thread.start()
    try:
        reader = registry.make_reader(f"glove5dt://{link.path}")
        with pytest.raises(readers.DeviceError, match="answered A with 0x42; expected 0x55"):
            reader.connect()
    finally:
        stop.set()
        thread.join()
        link.close()


def test_udp_port_in_use_is_reported():
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as blocker:
        blocker.bind(("127.0.0.1", 0))
        port = blocker.getsockname()[1]
        reader = registry.make_reader(f"freed+udp://127.0.0.1:{port}")
        with pytest.raises(
            TransportError,
            match=rf"cannot listen on 127\.0\.0\.1:{port}.*"
            r"expected freed\+udp://HOST:PORT",
        ):
            reader.connect()
    with pytest.raises(urls.UrlError, match="port 0 is out of range"):
        registry.make_reader("freed+udp://127.0.0.1:0")
    # Checked when the config is read, not at the first connect (retried for ever).
    with pytest.raises(urls.UrlError, match="'not-an-ip' is not an IP address to listen on"):
        registry.make_reader("vmc+udp://not-an-ip:39539")
    with pytest.raises(urls.UrlError, match=r"nosuchhost\.invalid"):
        registry.make_reader("freed+udp://nosuchhost.invalid:40000")


def test_a_udp_receiver_binds_exclusively():
    # Another local program must not be able to share (and so take) a device's port,
    # even when it asks for SO_REUSEADDR.
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    reader = registry.make_reader(f"freed+udp://127.0.0.1:{port}")
    reader.connect()
    try:
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as intruder:
            intruder.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            with pytest.raises(OSError):
                intruder.bind(("127.0.0.1", port))
    finally:
        reader.close()


@pytest.mark.parametrize("scheme", ["fastrak", "liberty", "flock", "glove5dt", "adc", "freed"])
def test_a_serial_url_without_a_device_path_is_refused_up_front(scheme):
    with pytest.raises(urls.UrlError, match=rf"{scheme}://: no device path \(expected {scheme}://"):
        registry.make_reader(f"{scheme}://")


def test_a_real_time_virtual_performer_samples_its_next_batch_ahead_and_alike():
    """In real time the batch after the current one is sampled on a worker while the
    current one streams (sampling it at its first frame's time made that frame late): the
    samples are the ones the motion gives for those frames, whichever thread made them."""
    import numpy as np

    from lucy_live.bridge.motion import open_motion

    url = "sim://clap?height=1.7&seed=1&speed=1"
    reader = registry.make_reader(url)
    reader.connect()
    batch = reader.BATCH
    records = []
    while len(records) < batch + 3:  # about 0.6 s of the performance, in real time
        records += reader.read()
    reference = open_motion(url).sample(np.arange(batch + 3) / reader.motion.rate_hz)
    got = np.array([samples.positions[index] for _t, samples, index in records])
    np.testing.assert_array_equal(got, reference.positions)
    reader.close()
