"""Reference trajectory and foot-position prediction over the MPC horizon.

State order (12,) as in ``convex_mpc``: [roll, pitch, yaw (ZYX Euler, rad), position (m),
angular velocity (rad/s), linear velocity (m/s)], all in the world frame.
"""

from __future__ import annotations

import math

import numpy as np

from solo_mpc.convex_mpc import N_FEET, N_STATE

DEFAULT_MAX_XY_ERROR = 0.05  # m, largest horizontal distance between reference and estimate
DEFAULT_MAX_Z_ERROR = 0.05  # m, largest height error the reference asks to correct
DEFAULT_MAX_YAW_ERROR = 0.2  # rad, largest yaw error the reference asks to correct


def _finite(name: str, value, shape: tuple[int, ...]) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if arr.shape != shape:
        raise ValueError(f"{name} must have shape {shape}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite")
    return arr


def clamp_reference_start(
    x0: np.ndarray,
    start_position: np.ndarray | None,
    start_yaw: float | None,
    body_height: float,
    max_xy_error: float = DEFAULT_MAX_XY_ERROR,
    max_z_error: float = DEFAULT_MAX_Z_ERROR,
    max_yaw_error: float = DEFAULT_MAX_YAW_ERROR,
) -> tuple[np.ndarray, float]:
    """Desired pose now, clamped near the estimate: ((3,) position world m, yaw rad).

    x0: (12,) estimated state. start_position: (3,) desired position (None: estimate xy and
    body_height). start_yaw: desired yaw, rad (None: estimate). The horizontal error is clamped
    in norm to max_xy_error (m), the height error to ±max_z_error (m), the yaw error (taken
    the shortest way round) to ±max_yaw_error (rad); the returned yaw is continuous with x0's.
    """
    x0 = _finite("x0", x0, (N_STATE,))
    for name, value in (
        ("max_xy_error", max_xy_error),
        ("max_z_error", max_z_error),
        ("max_yaw_error", max_yaw_error),
    ):
        if not np.isfinite(value) or value < 0.0:
            raise ValueError(f"{name} must be finite and >= 0, got {value!r}")
    if start_position is not None:
        start_position = _finite("start_position", start_position, (3,))
    if start_yaw is not None:
        start_yaw = float(_finite("start_yaw", start_yaw, ()))
    return _clamp_reference_start(
        x0, start_position, start_yaw, body_height, max_xy_error, max_z_error, max_yaw_error
    )


def _clamp_reference_start(
    x0: np.ndarray,
    start_position: np.ndarray | None,
    start_yaw: float | None,
    body_height: float,
    max_xy_error: float,
    max_z_error: float,
    max_yaw_error: float,
) -> tuple[np.ndarray, float]:
    """:func:`clamp_reference_start` on validated inputs (``start_yaw`` a float or None)."""
    pos_est = x0[3:6]
    if start_position is None:
        target = np.array([pos_est[0], pos_est[1], float(body_height)])
    else:
        target = start_position.copy()
    err_xy = target[:2] - pos_est[:2]
    norm_xy = math.sqrt(err_xy.dot(err_xy))  # = np.linalg.norm(err_xy), bit for bit
    if norm_xy > max_xy_error:
        err_xy *= max_xy_error / norm_xy
    p_start = np.empty(3)
    p_start[:2] = pos_est[:2] + err_xy
    # min/max: np.clip on one number (these are finite) costs more than the rest together.
    p_start[2] = pos_est[2] + min(max(target[2] - pos_est[2], -max_z_error), max_z_error)
    yaw_est = float(x0[2])
    if start_yaw is None:
        return p_start, yaw_est
    yaw_err = start_yaw - yaw_est
    yaw_err = (yaw_err + np.pi) % (2.0 * np.pi) - np.pi  # shortest way round
    return p_start, yaw_est + float(min(max(yaw_err, -max_yaw_error), max_yaw_error))


def reference_trajectory(
    x0: np.ndarray,
    cmd_velocity_heading: tuple[float, float] | np.ndarray,
    cmd_yaw_rate: float,
    horizon_steps: int,
    dt: float,
    body_height: float,
    start_position: np.ndarray | None = None,
    start_yaw: float | None = None,
    max_xy_error: float = DEFAULT_MAX_XY_ERROR,
    max_z_error: float = DEFAULT_MAX_Z_ERROR,
    max_yaw_error: float = DEFAULT_MAX_YAW_ERROR,
) -> np.ndarray:
    """(K, 12) reference states x_1 .. x_K (times dt, 2 dt, .., K dt from now).

    x0: (12,) current estimated state. cmd_velocity_heading: (vx, vy) m/s in the heading
    (yaw-only) frame. cmd_yaw_rate: rad/s. body_height: m, reference base height above the
    floor. start_position (3,) / start_yaw: optional desired pose now (e.g. the integrated
    command); it is clamped to within max_xy_error / max_z_error / max_yaw_error of the
    estimate so that a large drift does not ask for huge forces. Without it the reference
    starts at the estimate (xy, yaw) and at body_height (z, also clamped).

    Roll and pitch are 0; yaw integrates cmd_yaw_rate; the position integrates the command
    velocity rotated by the yaw at the middle of each step (exact for a constant yaw rate
    to second order); velocities are the command.
    """
    x0 = _finite("x0", x0, (N_STATE,))
    v_cmd = _finite("cmd_velocity_heading", cmd_velocity_heading, (2,))
    wz = float(_finite("cmd_yaw_rate", cmd_yaw_rate, ()))
    if not isinstance(horizon_steps, (int, np.integer)) or horizon_steps < 1:
        raise ValueError(f"horizon_steps must be a positive int, got {horizon_steps!r}")
    dt = float(_finite("dt", dt, ()))
    if dt <= 0.0:
        raise ValueError(f"dt must be > 0, got {dt!r}")
    height = float(_finite("body_height", body_height, ()))
    p_start, yaw_start = clamp_reference_start(
        x0, start_position, start_yaw, height, max_xy_error, max_z_error, max_yaw_error
    )
    return _reference_trajectory(p_start, yaw_start, v_cmd, wz, horizon_steps, dt)


def _reference_trajectory(
    p_start: np.ndarray,
    yaw_start: float,
    v_cmd: np.ndarray,
    wz: float,
    horizon_steps: int,
    dt: float,
) -> np.ndarray:
    """:func:`reference_trajectory` from its clamped start pose, on validated inputs
    (``v_cmd`` a (2,) float array, ``wz`` and ``dt`` floats)."""
    k = np.arange(1, horizon_steps + 1)
    yaw = yaw_start + wz * dt * k
    yaw_mid = yaw - 0.5 * wz * dt
    c, s = np.cos(yaw_mid), np.sin(yaw_mid)
    v_world_mid = np.stack([c * v_cmd[0] - s * v_cmd[1], s * v_cmd[0] + c * v_cmd[1]], axis=-1)
    ref = np.zeros((horizon_steps, N_STATE))
    ref[:, 2] = yaw
    ref[:, 3:5] = p_start[:2] + dt * np.cumsum(v_world_mid, axis=0)
    ref[:, 5] = p_start[2]
    ref[:, 8] = wz
    c, s = np.cos(yaw), np.sin(yaw)
    ref[:, 9] = c * v_cmd[0] - s * v_cmd[1]
    ref[:, 10] = s * v_cmd[0] + c * v_cmd[1]
    return ref


def add_flight_arcs(
    x_ref: np.ndarray, contact: np.ndarray, dt: float, gravity: float
) -> np.ndarray:
    """``x_ref`` (K, 12) with a ballistic height over every flight phase of ``contact``.

    A flight phase is a run of MPC steps ``[a, b)`` with no foot in stance (a pronk; a trot
    with duty factor below 0.5). Over it no force can act, so a flat height reference only
    asks the MPC to lose height it cannot win back: left as it is, the body fell 11 cm in a
    pronk's 0.15 s flights and sat down. The reference instead follows the arc that leaves the
    reference height at the take-off time ``a dt`` with the vertical velocity
    ``v0 = g (b - a) dt / 2`` and comes back to it at touchdown ``b dt``:
    ``z = h + v0 tau - g tau^2 / 2``, ``vz = v0 - g tau``, so the MPC pushes off in the stance
    before, the standard way a convex MPC jumps. Row ``k`` is the state at ``(k + 1) dt``. A
    flight that has begun (``a = 0``) or whose touchdown is past the horizon is left alone.
    ``contact``: (K, 4) bool. Returns a new array; without a flight phase ``x_ref`` itself.
    """
    airborne = ~contact.any(axis=1)
    if not airborne.any():
        return x_ref
    x_ref = x_ref.copy()
    steps = len(airborne)
    k = 0
    while k < steps:
        if not airborne[k]:
            k += 1
            continue
        start = k
        while k < steps and airborne[k]:
            k += 1
        if start == 0 or k == steps:
            continue  # under way, or touchdown past the horizon
        v0 = 0.5 * gravity * (k - start) * dt
        height = x_ref[start - 1, 5]
        x_ref[start - 1, 11] = v0  # take-off
        tau = (np.arange(start, k) + 1 - start) * dt
        x_ref[start:k, 5] = height + v0 * tau - 0.5 * gravity * tau**2
        x_ref[start:k, 11] = v0 - gravity * tau
    return x_ref


def predict_foot_positions(
    feet_world: np.ndarray,
    footholds_world: np.ndarray,
    contact: np.ndarray,
    com_world: np.ndarray,
) -> np.ndarray:
    """(K, 4, 3) foot positions relative to the CoM, world frame, m, over the horizon.

    feet_world: (4, 3) current foot positions, world, m. footholds_world: (4, 3) planned next
    foothold of each foot, world, m. contact: (K, 4) bool schedule (step k). com_world: (K, 3)
    predicted CoM positions at each step (e.g. reference positions plus the CoM offset), m.

    A foot in stance from now on stays where it is; once it has lifted off it is at its
    planned foothold (during the swing too: its force is zero then, so the value only needs
    to be finite). After a second lift-off inside the horizon the foothold is moved by the
    CoM displacement since the first touchdown (no later plan is known).
    """
    feet_world = _finite("feet_world", feet_world, (N_FEET, 3))
    footholds_world = _finite("footholds_world", footholds_world, (N_FEET, 3))
    contact = np.asarray(contact)
    if contact.ndim != 2 or contact.shape[1] != N_FEET:
        raise ValueError(f"contact must have shape (K, 4), got {contact.shape}")
    contact = contact.astype(bool)
    k = contact.shape[0]
    com_world = _finite("com_world", com_world, (k, 3))
    return _predict_foot_positions(feet_world, footholds_world, contact, com_world)


def _predict_foot_positions(
    feet_world: np.ndarray,
    footholds_world: np.ndarray,
    contact: np.ndarray,
    com_world: np.ndarray,
) -> np.ndarray:
    """:func:`predict_foot_positions` on validated inputs (``contact`` (K, 4) bool)."""
    k = contact.shape[0]
    positions = np.empty((k, N_FEET, 3))
    schedule = contact.tolist()  # plain bools: the loop below tests every (step, foot)
    for foot in range(N_FEET):
        current = feet_world[foot]
        since = 0  # first step at `current`; rows are written once per change, not per step
        first_touchdown: int | None = None
        for step in range(k):
            in_stance = schedule[step][foot]
            was_stance = schedule[step - 1][foot] if step > 0 else in_stance
            new = None
            if in_stance and not was_stance:  # touchdown
                if first_touchdown is None:
                    first_touchdown = step
                    new = footholds_world[foot]
                else:
                    shift = com_world[step] - com_world[first_touchdown]
                    new = footholds_world[foot] + np.array([shift[0], shift[1], 0.0])
            elif not in_stance and (step == 0 or was_stance) and first_touchdown is None:
                new = footholds_world[foot]  # first swing: heading for the foothold
            if new is not None:
                positions[since:step, foot] = current
                current, since = new, step
        positions[since:, foot] = current
    return positions - com_world[:, None, :]
