"""The realtime CPU wake-up latency hold (PM QoS on /dev/cpu_dma_latency) and its option."""

from __future__ import annotations

import os
import struct
from pathlib import Path

import pytest

from solo_sim_bridge.cpu_wakeup import (
    MAX_LATENCY_US,
    PM_QOS_DEVICE,
    cpu_wakeup_latency,
    parse_latency_us,
)
from solo_sim_bridge.launch import REALTIME_WAKEUP_LATENCY_US, _parser, wakeup_latency_request

ARGS = ["--scenario", "s.yaml"]


@pytest.mark.parametrize(
    ("text", "expected"), [("0", 0), (" 50 ", 50), ("OFF", None), ("off", None)]
)
def test_parse_accepts_whole_microseconds_and_off(text, expected):
    assert parse_latency_us(text) == expected


@pytest.mark.parametrize("text", ["", "x", "-1", "1.5", "nan", "inf", str(MAX_LATENCY_US + 1)])
def test_parse_rejects_anything_else_naming_the_option(text):
    with pytest.raises(ValueError, match="--cpu-wakeup-latency"):
        parse_latency_us(text)


def test_the_request_defaults_to_the_realtime_value_and_to_none_in_lockstep():
    parse = _parser().parse_args
    realtime = parse(ARGS + ["--mode", "realtime"])
    assert wakeup_latency_request(realtime) == REALTIME_WAKEUP_LATENCY_US
    assert wakeup_latency_request(parse(ARGS)) is None
    assert wakeup_latency_request(parse(ARGS + ["--cpu-wakeup-latency", "25"])) == 25
    off = ARGS + ["--mode", "realtime", "--cpu-wakeup-latency", "off"]
    assert wakeup_latency_request(parse(off)) is None


def test_a_bad_option_value_is_a_usage_error(capsys):
    with pytest.raises(SystemExit) as exit_info:
        _parser().parse_args(ARGS + ["--cpu-wakeup-latency", "-3"])
    assert exit_info.value.code == 2
    err = capsys.readouterr().err
    # named once, by argparse (and in the usage line, in brackets)
    assert "argument --cpu-wakeup-latency: must be in" in err
    assert err.count("--cpu-wakeup-latency") == 1 + err.count("[--cpu-wakeup-latency")


def test_the_hold_writes_one_native_int32_and_closes_its_descriptor(tmp_path):
    device = tmp_path / "cpu_dma_latency"
    device.write_bytes(b"")
    open_before = len(os.listdir("/proc/self/fd"))
    with cpu_wakeup_latency(7, device=device) as hold:
        assert hold.held and hold.requested_us == 7
        assert len(os.listdir("/proc/self/fd")) == open_before + 1
    assert device.read_bytes() == struct.pack("=i", 7)
    assert len(os.listdir("/proc/self/fd")) == open_before


def test_a_missing_device_is_reported_and_the_block_still_runs(tmp_path):
    ran = False
    with cpu_wakeup_latency(0, device=tmp_path / "absent") as hold:
        ran = True
    assert ran and not hold.held and hold.requested_us == 0
    assert "absent" in hold.detail and "No such file" in hold.detail


def test_not_requested_holds_nothing(tmp_path):
    with cpu_wakeup_latency(None, device=tmp_path / "never-opened") as hold:
        assert hold.as_dict() == {"requested_us": None, "held": False, "detail": "not requested"}


@pytest.mark.parametrize("bad", [-1, MAX_LATENCY_US + 1, 1.5, True, "0"])
def test_a_bad_request_raises_naming_it(bad, tmp_path):
    with pytest.raises(ValueError, match="max_us"):
        with cpu_wakeup_latency(bad, device=tmp_path / "x"):
            pass


@pytest.mark.skipif(
    not os.access(PM_QOS_DEVICE, os.R_OK | os.W_OK), reason="needs root for /dev/cpu_dma_latency"
)
def test_the_kernel_applies_the_request_while_held_and_drops_it_after():
    def current_target_us() -> int:  # reading the device gives the aggregated request
        return struct.unpack("=i", Path(PM_QOS_DEVICE).read_bytes()[:4])[0]

    before = current_target_us()
    if before == 0:
        pytest.skip("another process holds a 0 µs request already")
    with cpu_wakeup_latency(0) as hold:
        assert hold.held
        assert current_target_us() == 0
    assert current_target_us() == before
