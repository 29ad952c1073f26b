"""Keep DDS on this machine. Every entry point calls :func:`configure_local_dds` before
``rclpy.init``.

Fast DDS discovers over the LAN by default. ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` makes
discovery unicast to 127.0.0.1 and data go over shared memory (SOLO12_FACTS: 0 packets seen on the
external interface). A per-run ``ROS_DOMAIN_ID`` keeps two runs on one machine apart.

A user who really wants a multi-machine graph opts out explicitly with ``SOLO_ALLOW_NETWORK=1``
(then their own ``ROS_AUTOMATIC_DISCOVERY_RANGE``/``ROS_STATIC_PEERS`` apply).

The project's Fast DDS participant profile (``fastdds_profile.xml`` beside this module: discovery
announcements every 0.5 s instead of 3 s, so a restarted node is heard again within about half a
second) is the default through ``FASTRTPS_DEFAULT_PROFILES_FILE``, the variable Fast DDS 2.14
reads; a profile file the user set, or an opt-out, keeps the user's own.
"""

from __future__ import annotations

import os
from collections.abc import MutableMapping
from pathlib import Path

OPT_OUT_VARIABLE = "SOLO_ALLOW_NETWORK"
PROFILES_VARIABLE = "FASTRTPS_DEFAULT_PROFILES_FILE"
DEFAULT_PROFILE = Path(__file__).with_name("fastdds_profile.xml")
DOMAIN_ID_RANGE = (1, 100)  # inclusive; keeps well inside the Linux port range for 32 participants


def network_opt_out(env: MutableMapping[str, str] | None = None) -> bool:
    """True when the user explicitly asked for DDS beyond this machine."""
    env = os.environ if env is None else env
    return env.get(OPT_OUT_VARIABLE, "").strip().lower() in ("1", "true", "yes")


def pick_domain_id(seed: int | None = None) -> int:
    """A domain id in ``DOMAIN_ID_RANGE`` derived from ``seed`` (default: this process id)."""
    lo, hi = DOMAIN_ID_RANGE
    seed = os.getpid() if seed is None else seed
    return lo + seed % (hi - lo + 1)


def configure_local_dds(
    env: MutableMapping[str, str] | None = None, domain_id: int | None = None
) -> dict[str, str]:
    """Set the variables that keep DDS local, in ``env`` (default ``os.environ``).

    - ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` unless the user opted out;
    - ``ROS_DOMAIN_ID``: ``domain_id`` if given, else the user's own if set, else a per-run id;
    - ``ROS_LOCALHOST_ONLY`` is removed: it is deprecated in Jazzy and conflicts with the range;
    - ``FASTRTPS_DEFAULT_PROFILES_FILE``: the project's profile, unless the user set one or
      opted out (a multi-machine graph keeps its own DDS configuration).

    Returns the values set. Must run before ``rclpy.init`` (the middleware reads them there).
    """
    env = os.environ if env is None else env
    chosen: dict[str, str] = {}
    if not network_opt_out(env):
        env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
        env.pop("ROS_STATIC_PEERS", None)
        chosen["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env.pop("ROS_LOCALHOST_ONLY", None)
    if not network_opt_out(env) and not env.get(PROFILES_VARIABLE, "").strip():
        env[PROFILES_VARIABLE] = str(DEFAULT_PROFILE)
        chosen[PROFILES_VARIABLE] = str(DEFAULT_PROFILE)
    if domain_id is not None:
        if not 0 <= domain_id <= 232:
            raise ValueError(f"domain_id must be in [0, 232], got {domain_id}")
        env["ROS_DOMAIN_ID"] = str(domain_id)
    elif not env.get("ROS_DOMAIN_ID", "").strip():
        env["ROS_DOMAIN_ID"] = str(pick_domain_id())
    else:
        user = env["ROS_DOMAIN_ID"].strip()
        if not user.isdigit() or not 0 <= int(user) <= 232:
            raise ValueError(f"ROS_DOMAIN_ID must be an integer in [0, 232], got {user!r}")
        env["ROS_DOMAIN_ID"] = user
    chosen["ROS_DOMAIN_ID"] = env["ROS_DOMAIN_ID"]
    return chosen
