"""Configuration of the simulation bridge node (one ROS parameter per field)."""

from __future__ import annotations

import math
from dataclasses import dataclass

MODES = ("lockstep", "realtime")


@dataclass(frozen=True)
class BridgeConfig:
    """How the bridge drives the simulation and stands in for the motor drivers."""

    mode: str = "lockstep"  # lockstep: advance only on the tick's command; realtime: wall clock
    control_period: float = 0.002  # s of sim time per control tick (2 physics steps of 1 ms)
    physics_dt: float = 0.001  # s, MuJoCo timestep (1 kHz)
    lockstep_timeout: float = 0.5  # s wall: longest wait for one tick's command before stepping on
    startup_timeout: float = 60.0  # s wall: longest wait for the graph and the first command
    watchdog_timeout: float = 0.05  # s sim: no valid command for this long -> joint damping
    watchdog_damping: float = 0.2  # Nm s/rad, damping gain while the watchdog holds the robot
    duration: float = 0.0  # s sim; 0 = the scenario's duration (or run until stopped)
    scenario_path: str = ""  # scenario YAML: commands, gait changes and pushes to play
    summary_path: str = ""  # where to write the run summary as JSON at the end ("" = nowhere)
    expected_nodes: str = ""  # comma-separated node names to wait for before the first tick
    sensor_noise: bool = False  # seeded noise on encoders and IMU
    seed: int = 0  # noise seed
    friction: float = 1.0  # floor friction coefficient
    message_loss: float = 0.0  # test option: fraction of sensor and of command messages dropped
    command_delay_ticks: int = 0  # test option: apply each command this many ticks late
    # test option: this fraction of the commands comes 1..late_command_max_ticks ticks later
    # still (uniform, seeded); the motors apply the newest command that has come, as in realtime
    late_command_fraction: float = 0.0
    late_command_max_ticks: int = 4  # test option: the most ticks a late command comes late
    # test option: each command reaches the motors this many s into its tick (a whole number of
    # physics steps, less than a tick); until then they hold the one before, as in realtime
    command_arrival_s: float = 0.0
    fall_height: float = 0.05  # m: a base below this counts as a fall (damped sitting: ~0.067)
    fall_tilt: float = 1.0  # rad: a base tilted more than this counts as a fall
    # realtime: the first this many s of sim time are stepped in lockstep (each tick waits for
    # its command), so every node has paid its first-call costs, and the seven processes' DDS
    # discovery has settled, before the wall clock paces it. With 0.5 s, 7 of 25 realtime soaks
    # of one day fell within 1.3-2.6 s (in one, stance compute at a median 7 ms and 15 MPC
    # fallbacks in the first 0.75 s paced); with 3 s the next ones did not fall early
    realtime_warmup: float = 3.0

    def __post_init__(self) -> None:
        if self.mode not in MODES:
            raise ValueError(f"mode must be one of {MODES}, got {self.mode!r}")
        positive = (
            "control_period",
            "physics_dt",
            "lockstep_timeout",
            "startup_timeout",
            "watchdog_timeout",
            "friction",
            "fall_tilt",
        )
        if isinstance(self.realtime_warmup, bool) or not (
            isinstance(self.realtime_warmup, (int, float)) and 0.0 <= self.realtime_warmup <= 10.0
        ):
            raise ValueError(f"realtime_warmup must be in [0, 10] s, got {self.realtime_warmup!r}")
        for name in positive:
            value = getattr(self, name)
            if isinstance(value, bool) or not (
                isinstance(value, (int, float)) and math.isfinite(value) and value > 0
            ):
                raise ValueError(f"{name} must be a finite number > 0, got {value!r}")
        for name in ("watchdog_damping", "duration", "fall_height"):
            value = getattr(self, name)
            if isinstance(value, bool) or not (
                isinstance(value, (int, float)) and math.isfinite(value) and value >= 0
            ):
                raise ValueError(f"{name} must be a finite number >= 0, got {value!r}")
        if isinstance(self.message_loss, bool) or not (
            isinstance(self.message_loss, (int, float)) and 0.0 <= self.message_loss <= 0.5
        ):
            raise ValueError(
                f"message_loss must be a fraction in [0, 0.5], got {self.message_loss!r}"
            )
        ratio = self.control_period / self.physics_dt
        if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
            raise ValueError(
                f"control_period ({self.control_period}) must be a whole multiple of "
                f"physics_dt ({self.physics_dt})"
            )
        for name, low in (("command_delay_ticks", 0), ("late_command_max_ticks", 1)):
            ticks = getattr(self, name)
            if isinstance(ticks, bool) or not isinstance(ticks, int) or not low <= ticks <= 50:
                raise ValueError(f"{name} must be an integer in [{low}, 50], got {ticks!r}")
        arrival = self.command_arrival_s
        if isinstance(arrival, bool) or not (
            isinstance(arrival, (int, float)) and 0.0 <= arrival < self.control_period
        ):
            raise ValueError(
                f"command_arrival_s must be in [0, control_period = {self.control_period}) s, "
                f"got {arrival!r}"
            )
        steps = arrival / self.physics_dt
        if abs(steps - round(steps)) > 1e-9:
            raise ValueError(
                f"command_arrival_s ({arrival}) must be a whole multiple of "
                f"physics_dt ({self.physics_dt})"
            )
        late = self.late_command_fraction
        if isinstance(late, bool) or not (isinstance(late, (int, float)) and 0.0 <= late <= 1.0):
            raise ValueError(f"late_command_fraction must be a fraction in [0, 1], got {late!r}")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise ValueError(f"seed must be >= 0 and an integer, got {self.seed!r}")
        for name in ("scenario_path", "summary_path", "expected_nodes"):
            if not isinstance(getattr(self, name), str):
                raise ValueError(f"{name} must be a string, got {getattr(self, name)!r}")
        if not isinstance(self.sensor_noise, bool):
            raise ValueError(f"sensor_noise must be true or false, got {self.sensor_noise!r}")

    @property
    def substeps(self) -> int:
        return int(round(self.control_period / self.physics_dt))

    @property
    def arrival_steps(self) -> int:
        """Physics steps of each tick that still hold the previous command."""
        return int(round(self.command_arrival_s / self.physics_dt))

    @property
    def control_period_ns(self) -> int:
        return int(round(self.control_period * 1e9))

    @property
    def expected_node_names(self) -> tuple[str, ...]:
        return tuple(n.strip() for n in self.expected_nodes.split(",") if n.strip())


# Noise levels of the simulated sensors when ``sensor_noise`` is on (typical of Solo-12's
# encoders and its IMU): rad, rad/s, rad/s, m/s^2, rad.
SENSOR_NOISE = {
    "joint_position_noise": 1e-3,
    "joint_velocity_noise": 0.05,
    "gyro_noise": 0.01,
    "accel_noise": 0.1,
    "orientation_noise": 0.005,
}
