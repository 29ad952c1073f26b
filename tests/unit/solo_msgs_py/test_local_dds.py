"""configure_local_dds: DDS stays on this machine unless the user opts out explicitly."""

from __future__ import annotations

import pytest

from solo_msgs_py.local_dds import (
    DEFAULT_PROFILE,
    DOMAIN_ID_RANGE,
    OPT_OUT_VARIABLE,
    PROFILES_VARIABLE,
    configure_local_dds,
    network_opt_out,
    pick_domain_id,
)


def test_empty_env_gets_localhost_and_a_domain_id() -> None:
    env: dict[str, str] = {}
    chosen = configure_local_dds(env)
    assert env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST"
    lo, hi = DOMAIN_ID_RANGE
    assert lo <= int(env["ROS_DOMAIN_ID"]) <= hi
    assert chosen == {
        "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST",
        "ROS_DOMAIN_ID": env["ROS_DOMAIN_ID"],
        PROFILES_VARIABLE: str(DEFAULT_PROFILE),
    }


def test_the_default_profile_announces_often_and_a_users_profile_is_kept() -> None:
    import xml.etree.ElementTree as ET

    ns = {"f": "http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles"}
    root = ET.parse(DEFAULT_PROFILE).getroot()
    participant = root.find("f:participant", ns)
    assert participant is not None and participant.get("is_default_profile") == "true"
    discovery = participant.find("f:rtps/f:builtin/f:discovery_config", ns)
    announce = discovery.find("f:leaseAnnouncement", ns)
    assert float(announce.find("f:sec", ns).text) + 1e-9 * float(
        announce.find("f:nanosec", ns).text
    ) == pytest.approx(0.5)
    # nothing in it opens discovery beyond this machine
    assert root.find(".//f:initialPeersList", ns) is None
    assert root.find(".//f:userTransports", ns) is None
    env = {PROFILES_VARIABLE: "/home/me/my_profile.xml"}
    chosen = configure_local_dds(env)
    assert env[PROFILES_VARIABLE] == "/home/me/my_profile.xml"
    assert PROFILES_VARIABLE not in chosen


def test_does_not_touch_os_environ_when_given_a_dict(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("ROS_DOMAIN_ID", "77")
    configure_local_dds({}, domain_id=5)
    import os

    assert os.environ["ROS_DOMAIN_ID"] == "77"


def test_defaults_to_os_environ(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("ROS_AUTOMATIC_DISCOVERY_RANGE", raising=False)
    monkeypatch.delenv(OPT_OUT_VARIABLE, raising=False)
    configure_local_dds(domain_id=9)
    import os

    assert os.environ["ROS_DOMAIN_ID"] == "9"
    assert os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST"


def test_keeps_the_users_domain_id() -> None:
    env = {"ROS_DOMAIN_ID": "42"}
    assert configure_local_dds(env)["ROS_DOMAIN_ID"] == "42"
    assert env["ROS_DOMAIN_ID"] == "42"


def test_blank_domain_id_is_replaced() -> None:
    env = {"ROS_DOMAIN_ID": "  "}
    configure_local_dds(env)
    assert env["ROS_DOMAIN_ID"].isdigit()


@pytest.mark.parametrize("domain_id", [0, 1, 150, 232])
def test_explicit_domain_id_wins(domain_id: int) -> None:
    env = {"ROS_DOMAIN_ID": "42"}
    configure_local_dds(env, domain_id=domain_id)
    assert env["ROS_DOMAIN_ID"] == str(domain_id)


@pytest.mark.parametrize("domain_id", [-1, 233, 1000])
def test_bad_domain_id_rejected(domain_id: int) -> None:
    env: dict[str, str] = {}
    with pytest.raises(ValueError, match="domain_id"):
        configure_local_dds(env, domain_id=domain_id)


@pytest.mark.parametrize("value", ["1", "true", "YES", " yes "])
def test_opt_out_keeps_the_users_discovery(value: str) -> None:
    env = {
        OPT_OUT_VARIABLE: value,
        "ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET",
        "ROS_STATIC_PEERS": "10.0.0.2",
        "ROS_LOCALHOST_ONLY": "1",
    }
    assert network_opt_out(env)
    chosen = configure_local_dds(env, domain_id=3)
    assert env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "SUBNET"
    assert env["ROS_STATIC_PEERS"] == "10.0.0.2"
    assert "ROS_LOCALHOST_ONLY" not in env
    assert chosen == {"ROS_DOMAIN_ID": "3"}


@pytest.mark.parametrize("value", ["", "0", "no", "false"])
def test_no_opt_out(value: str) -> None:
    env = {OPT_OUT_VARIABLE: value, "ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET"}
    assert not network_opt_out(env)
    configure_local_dds(env)
    assert env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST"


def test_removes_localhost_only_and_static_peers() -> None:
    env = {"ROS_LOCALHOST_ONLY": "1", "ROS_STATIC_PEERS": "192.168.1.5"}
    configure_local_dds(env)
    assert "ROS_LOCALHOST_ONLY" not in env
    assert "ROS_STATIC_PEERS" not in env


@pytest.mark.parametrize("seed", [0, 1, 99, 100, 12345, 2**31])
def test_pick_domain_id_in_range(seed: int) -> None:
    lo, hi = DOMAIN_ID_RANGE
    assert lo <= pick_domain_id(seed) <= hi
    assert pick_domain_id(seed) == pick_domain_id(seed)
    assert lo <= pick_domain_id() <= hi
