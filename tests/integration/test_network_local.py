"""No DDS packet leaves loopback, even when the user's shell sets no ROS variable.

A packet capture on every non-loopback interface runs while ``solo-launch`` brings up a graph
of separate processes. DDS uses UDP ports from 7400 up (7400 + 250 * domain + offsets) and the
multicast group 239.255.0.1; the capture filter looks for exactly those.
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

DDS_FILTER = "udp and (dst portrange 7400-65535 or dst net 239.255.0.0/16)"
LAUNCH_TIMEOUT_S = 120.0


def _external_interfaces() -> list[str]:
    """Non-loopback interfaces that are up (a capture on a down interface fails)."""
    names = []
    for name in sorted(os.listdir("/sys/class/net")):
        state = Path("/sys/class/net", name, "operstate")
        if name != "lo" and state.exists() and state.read_text().strip() == "up":
            names.append(name)
    return names


@pytest.mark.skipif(shutil.which("tcpdump") is None, reason="tcpdump is not installed")
@pytest.mark.skipif(os.geteuid() != 0, reason="a packet capture needs root")
def test_no_dds_packet_leaves_loopback(tmp_path: Path) -> None:
    interfaces = _external_interfaces()
    if not interfaces:
        pytest.skip("this machine has no network interface besides loopback")
    scenario = tmp_path / "stand.yaml"
    scenario.write_text("duration: 1.0\ngait: stand\n")
    captures = []
    for name in interfaces:
        pcap = tmp_path / f"{name}.pcap"
        proc = subprocess.Popen(
            ["tcpdump", "-i", name, "-n", "-U", "-w", str(pcap), DDS_FILTER],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        captures.append((proc, pcap))
    time.sleep(1.0)  # let tcpdump open its sockets
    env = {
        k: v
        for k, v in os.environ.items()
        if not k.startswith("ROS_") and k != "SOLO_ALLOW_NETWORK"
    }
    try:
        run = subprocess.run(
            [sys.executable, "-m", "solo_sim_bridge.launch", "--scenario", str(scenario)],
            env=env,
            capture_output=True,
            text=True,
            timeout=LAUNCH_TIMEOUT_S,
        )
    finally:
        time.sleep(0.5)
        for proc, _ in captures:
            proc.send_signal(signal.SIGINT)
            proc.wait(timeout=10)
    assert run.returncode == 0, run.stdout + run.stderr
    for proc, pcap in captures:
        if not pcap.exists():
            pytest.fail(f"tcpdump wrote no capture file {pcap} (exit {proc.returncode})")
        read = subprocess.run(
            ["tcpdump", "-r", str(pcap), "-n"], capture_output=True, text=True, timeout=30
        )
        packets = [line for line in read.stdout.splitlines() if line.strip()]
        assert packets == [], f"DDS packets on {pcap.stem}: {packets[:5]}"
