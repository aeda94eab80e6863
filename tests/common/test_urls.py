"""The one URL and HOST:PORT parser of both programs: typed accessors, and errors that
quote the form and name the bad part."""

import pytest

from lucy_live.bridge.cli import make_emulator
from lucy_live.bridge.performers import open_performer
from lucy_live.common import urls

FORM = "x://HOST:PORT"


def test_host_port_splits_ipv4_and_ipv6():
    assert urls.host_port("127.0.0.1:40000", FORM) == ("127.0.0.1", 40000)
    assert urls.host_port("[::1]:40000", FORM) == ("::1", 40000)
    assert urls.host_port(":40000", FORM, default_host="") == ("", 40000)


@pytest.mark.parametrize(
    "text, bad",
    [
        ("127.0.0.1", "no port in '127.0.0.1'"),
        ("127.0.0.1:http", "port 'http' is not a number"),
        ("127.0.0.1:70000", "port 70000 is out of range"),
        (":40000", "no host before the port"),
    ],
)
def test_host_port_errors_name_the_bad_part_and_quote_the_form(text, bad):
    with pytest.raises(urls.UrlError, match=bad) as error:
        urls.host_port(text, FORM)
    assert FORM in str(error.value)


def test_number_or_a_word():
    url = urls.parse("sim://clap?speed=max&rate=2.5", "sim://MOTION")
    assert url.number_or("speed", "max", "F") is None
    assert url.number_or("rate", "max", "F") == 2.5


def test_performer_urls_go_through_the_one_parser():
    # The typed parser refuses a parameter given twice (the hand-split one kept the last).
    with pytest.raises(urls.UrlError, match="parameter seed is given twice"):
        open_performer("sim://clap?seed=1&seed=2")
    with pytest.raises(urls.UrlError, match=r"seed=1\.5 is not a whole number"):
        open_performer("sim://clap?seed=1.5")


def test_an_emulator_destination_goes_through_the_one_parser():
    with pytest.raises(urls.UrlError, match=r"--to HOST:PORT.*") as error:
        make_emulator("freed", to="127.0.0.1", motion_url="sim://camera")
    assert "no port in '127.0.0.1'" in str(error.value)


def test_a_receivers_udp_url_joins_a_multicast_host_and_binds_any_other():
    form = "udp://HOST:PORT"
    group = urls.udp_listen("udp://239.255.76.67:47474", form)
    assert (group.host, group.port, group.group) == ("239.255.76.67", 47474, "239.255.76.67")
    unicast = urls.udp_listen("udp://127.0.0.1:47476", form)
    assert unicast.group is None and unicast.port == 47476
    assert urls.udp_listen("udp://:47477", form).host == ""  # every interface
    assert urls.is_multicast("224.0.0.1") and not urls.is_multicast("studio-pc")
    with pytest.raises(urls.UrlError, match=r"scheme 'tcp' is not udp \(expected udp://HOST:PORT"):
        urls.udp_listen("tcp://127.0.0.1:1", form)
    with pytest.raises(urls.UrlError, match="udp://HOST:PORT"):
        urls.udp_listen("udp://127.0.0.1:1?x=2", form)
