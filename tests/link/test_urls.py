"""Connection URLs: both styles map to the same LinkUrl; bad URLs are one clear UserError."""

import pytest

from offboard_fxt.errors import UserError
from offboard_fxt.link.urls import DEFAULT_BAUD, parse_url


@pytest.mark.parametrize(
    "text, kind, host, port",
    [
        ("udpin:0.0.0.0:14540", "udpin", "0.0.0.0", 14540),
        ("udpin://0.0.0.0:14540", "udpin", "0.0.0.0", 14540),
        ("udpout://127.0.0.1:14580", "udpout", "127.0.0.1", 14580),
        ("udpout:127.0.0.1:14580", "udpout", "127.0.0.1", 14580),
        ("udp://:14540", "udpin", "0.0.0.0", 14540),
        ("udp:127.0.0.1:14550", "udpin", "127.0.0.1", 14550),
        ("127.0.0.1:14550", "udpin", "127.0.0.1", 14550),
        ("tcp://127.0.0.1:5760", "tcpout", "127.0.0.1", 5760),
        ("tcp:127.0.0.1:5760", "tcpout", "127.0.0.1", 5760),
        ("tcpout://127.0.0.1:5760", "tcpout", "127.0.0.1", 5760),
        ("tcpin://0.0.0.0:5760", "tcpin", "0.0.0.0", 5760),
    ],
)
def test_socket_urls_in_both_styles_parse_to_kind_host_port(text, kind, host, port):
    # GIVEN a URL in the pymavlink or the MAVSDK style / WHEN parsed
    u = parse_url(text)
    # THEN kind, host and port are the ones it names
    assert (u.kind, u.host, u.port) == (kind, host, port)


def test_pymavlink_and_mavsdk_renderings_round_trip():
    # GIVEN a MAVSDK-style URL, WHEN rendered for pymavlink and back for MAVSDK
    u = parse_url("tcp://127.0.0.1:5760")
    # THEN each library gets its own spelling of the same endpoint
    assert u.pymavlink() == "tcp:127.0.0.1:5760"
    assert u.mavsdk() == "tcpout://127.0.0.1:5760"
    assert parse_url(u.pymavlink()) .mavsdk() == u.mavsdk()
    assert parse_url("udpin:0.0.0.0:14540").mavsdk() == "udpin://0.0.0.0:14540"


@pytest.mark.parametrize(
    "text, device, baud, flow",
    [
        ("serial:///dev/ttyACM0:57600", "/dev/ttyACM0", 57600, False),
        ("serial_flowcontrol:///dev/ttyUSB0:921600", "/dev/ttyUSB0", 921600, True),
        ("/dev/ttyUSB0:921600", "/dev/ttyUSB0", 921600, False),
        ("/dev/pts/7", "/dev/pts/7", DEFAULT_BAUD, False),
        ("COM3:115200", "COM3", 115200, False),
    ],
)
def test_serial_urls_give_device_and_baud(text, device, baud, flow):
    # GIVEN a serial URL / WHEN parsed / THEN the device, baud and flow control are kept
    u = parse_url(text)
    assert (u.kind, u.device, u.baud, u.flow_control) == ("serial", device, baud, flow)
    assert u.pymavlink() == device


@pytest.mark.parametrize(
    "text, words",
    [
        ("", "empty"),
        ("udpin://0.0.0.0:99999", "port must be 1..65535"),
        ("udpin://0.0.0.0:abc", "port"),
        ("udpout://0.0.0.0:14580", "cannot send to 0.0.0.0"),
        ("quic://1.2.3.4:5", "unknown scheme"),
        ("serial:///dev/ttyS0:fast", "baud rate must be a positive integer"),
        ("hello", "not understood"),
        ("udpout://:14580", "needs a host"),
    ],
)
def test_bad_urls_raise_one_line_user_errors(text, words):
    # GIVEN a malformed URL / WHEN parsed / THEN a UserError names it and what is wrong
    with pytest.raises(UserError) as ei:
        parse_url(text)
    msg = str(ei.value)
    assert words in msg and "\n" not in msg
