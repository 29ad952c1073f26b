"""Analytic forward/inverse kinematics of one Solo-12 leg (paper §III-A, §III-B).

Geometry (URDF of example-robot-data, see ``SOLO12_FACTS.md``), per leg with the signs
``sx = +1`` front / ``-1`` hind and ``sy = +1`` left / ``-1`` right:

- HAA joint at ``(sx * 0.1946, sy * 0.0875, 0)`` in ``base_link``, axis x;
- HAA -> HFE ``(0, sy * 0.014, 0)``, axis y;
- HFE -> KFE ``(0, sy * 0.03745, -0.16)``, axis y;
- KFE -> foot ball centre ``(0, sy * 0.008, -0.16)``.

All three joints have zero rotation in their placement, so with ``q = 0`` the leg hangs
straight down. Because HFE and KFE share the y direction, the three y offsets add up to one
lateral offset of the foot from the HAA axis, ``d = 0.014 + 0.03745 + 0.008 = 0.05945`` m,
and the sagittal chain is a planar 2-link arm with thigh ``l2 = 0.16`` m and shank
``l3 = 0.16`` m. Mapping to the paper's symbols: the IK's ``l1`` (eq. 4-9) is this lateral
offset ``d = 0.05945`` m and its ``l2``/``l3`` are thigh and shank; in the FK (eq. 1-3)
``L3``/``L4`` are thigh and shank and ``L1``/``L2`` are hip offsets of the paper's own hip
frame (a different axis convention). Here the hip offset is the HAA placement in
``base_link`` above, so eq. 1-3 are not used literally.

Derivation, with ``c2 = cos q2``, ``s23 = sin(q2 + q3)`` etc.: in the HAA frame before the
HAA rotation the foot is at

    u = (-l2 s2 - l3 s23,  sy d,  -l2 c2 - l3 c23)

and ``p = p_haa + Rx(q1) u``. The IK inverts this in two steps: the HAA angle from the
(y, z) components (the HAA rotation preserves ``u_y^2 + u_z^2``, and we always take the
solution with the foot *below* the HFE axis, ``u_z < 0``),
then the planar 2-link IK for HFE/KFE. The knee has two branches: ``q3 < 0`` (front legs
in the standing pose ``[0, 0.8, -1.6]``) and ``q3 > 0`` (hind legs ``[0, -0.8, 1.6]``).

Leg arguments are an index 0..3 or a name in ``LEGS`` (``"FL" "FR" "HL" "HR"``).
All positions are in metres in ``base_link``, angles in rad.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from solo_msgs_py.robot import LEGS

HAA_X = 0.1946  # m, |x| of the HAA joints in base_link
HAA_Y = 0.0875  # m, |y| of the HAA joints in base_link
HAA_TO_HFE_Y = 0.014  # m
HFE_TO_KFE_Y = 0.03745  # m
KFE_TO_FOOT_Y = 0.008  # m
THIGH_LENGTH = 0.16  # m, l2: HFE -> KFE along -z
SHANK_LENGTH = 0.16  # m, l3: KFE -> foot ball centre along -z
LATERAL_OFFSET = HAA_TO_HFE_Y + HFE_TO_KFE_Y + KFE_TO_FOOT_Y  # m, d = 0.05945

KNEE_DEFAULT = "default"  # front legs q3 <= 0, hind legs q3 >= 0 (standing pose)
KNEE_NEGATIVE = "negative"  # q3 <= 0
KNEE_POSITIVE = "positive"  # q3 >= 0
KNEE_BRANCHES = (KNEE_DEFAULT, KNEE_NEGATIVE, KNEE_POSITIVE)

IK_OK = "ok"
IK_CLAMPED = "clamped"  # target outside the workspace: nearest reachable point used

# Relative margin kept from full stretch so the clamped pose is not exactly singular.
_REACH_MARGIN = 1e-9  # dimensionless


class IkResult(NamedTuple):
    """Result of :func:`inverse_kinematics`.

    ``q``: (3,) joint angles [HAA, HFE, KFE] in rad; ``status``: ``"ok"`` or ``"clamped"``;
    ``residual``: distance in metres between the reached foot position and the target.
    """

    q: np.ndarray
    status: str
    residual: float


def leg_index(leg: int | str) -> int:
    """Index 0..3 of a leg given by index or by name; ValueError otherwise."""
    if isinstance(leg, str):
        if leg not in LEGS:
            raise ValueError(f"leg: unknown leg name {leg!r}, expected one of {LEGS}")
        return LEGS.index(leg)
    if isinstance(leg, (int, np.integer)) and not isinstance(leg, bool) and 0 <= leg < 4:
        return int(leg)
    raise ValueError(f"leg: expected an index 0..3 or a name in {LEGS}, got {leg!r}")


def leg_signs(leg: int | str) -> tuple[float, float]:
    """(sx, sy): +1/-1 for front/hind and left/right."""
    i = leg_index(leg)
    sx = 1.0 if LEGS[i][0] == "F" else -1.0
    sy = 1.0 if LEGS[i][1] == "L" else -1.0
    return sx, sy


def hip_position(leg: int | str) -> np.ndarray:
    """(3,) HAA joint origin in base_link, metres."""
    sx, sy = leg_signs(leg)
    return np.array([sx * HAA_X, sy * HAA_Y, 0.0])


def check_vector(name: str, value: object, length: int) -> np.ndarray:
    """``value`` as a finite float (length,) array, else ValueError naming ``name``."""
    arr = np.asarray(value, dtype=float)
    if arr.shape != (length,):
        raise ValueError(f"{name}: expected shape ({length},), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name}: must be finite, got {arr}")
    return arr


def cross3(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cross product of two (3,) vectors (np.cross is ~10x slower for single vectors)."""
    return np.array(
        [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
    )


def _rot_x(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def _sagittal(q: np.ndarray, sy: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """u, du/dq2, du/dq3 (each (3,)) in the HAA frame before the HAA rotation."""
    s2, c2 = np.sin(q[1]), np.cos(q[1])
    s23, c23 = np.sin(q[1] + q[2]), np.cos(q[1] + q[2])
    u = np.array(
        [
            -THIGH_LENGTH * s2 - SHANK_LENGTH * s23,
            sy * LATERAL_OFFSET,
            -THIGH_LENGTH * c2 - SHANK_LENGTH * c23,
        ]
    )
    du2 = np.array([u[2], 0.0, -u[0]])
    du3 = np.array([-SHANK_LENGTH * c23, 0.0, SHANK_LENGTH * s23])
    return u, du2, du3


_EX = np.array([1.0, 0.0, 0.0])


def foot_position(leg: int | str, q_leg: np.ndarray) -> np.ndarray:
    """(3,) foot ball centre in base_link, metres, for joint angles ``q_leg`` (3,) rad."""
    q = check_vector("q_leg", q_leg, 3)
    _, sy = leg_signs(leg)
    u, _, _ = _sagittal(q, sy)
    return hip_position(leg) + _rot_x(q[0]) @ u


def foot_jacobian(leg: int | str, q_leg: np.ndarray) -> np.ndarray:
    """(3, 3) d p_foot / d q_leg in base_link, metres per rad (columns HAA, HFE, KFE)."""
    q = check_vector("q_leg", q_leg, 3)
    _, sy = leg_signs(leg)
    u, du2, du3 = _sagittal(q, sy)
    rx = _rot_x(q[0])
    return np.column_stack([cross3(_EX, rx @ u), rx @ du2, rx @ du3])


def foot_jacobian_dot(leg: int | str, q_leg: np.ndarray, dq_leg: np.ndarray) -> np.ndarray:
    """(3, 3) time derivative of :func:`foot_jacobian` along ``dq_leg`` (3,) rad/s, m/(rad s)."""
    q = check_vector("q_leg", q_leg, 3)
    dq = check_vector("dq_leg", dq_leg, 3)
    _, sy = leg_signs(leg)
    u, du2, du3 = _sagittal(q, sy)
    rx = _rot_x(q[0])
    # Time derivatives of the HAA-frame quantities (HAA rotation excluded).
    du = du2 * dq[1] + du3 * dq[2]
    d_du2 = np.array([du[2], 0.0, -du[0]])
    w23 = dq[1] + dq[2]
    s23, c23 = np.sin(q[1] + q[2]), np.cos(q[1] + q[2])
    d_du3 = np.array([SHANK_LENGTH * s23 * w23, 0.0, SHANK_LENGTH * c23 * w23])
    # d/dt (Rx v) = dq1 ex x (Rx v) + Rx dv.
    p_dot = cross3(_EX, rx @ u) * dq[0] + rx @ du
    col1 = cross3(_EX, p_dot)
    col2 = dq[0] * cross3(_EX, rx @ du2) + rx @ d_du2
    col3 = dq[0] * cross3(_EX, rx @ du3) + rx @ d_du3
    return np.column_stack([col1, col2, col3])


def _wrap(angle: float) -> float:
    return float((angle + np.pi) % (2.0 * np.pi) - np.pi)


def inverse_kinematics(leg: int | str, p_base: np.ndarray, knee: str = KNEE_DEFAULT) -> IkResult:
    """Analytic IK: joint angles (3,) rad that put the foot ball centre at ``p_base``.

    ``p_base``: (3,) target in base_link, metres. ``knee``: ``"default"`` (front legs
    ``q3 <= 0``, hind legs ``q3 >= 0``), ``"negative"`` or ``"positive"``. The solution keeps
    the foot below the HFE axis in the leg plane. A target outside the workspace (too far,
    or inside the cylinder of radius ``d`` around the HAA axis) is replaced by the nearest
    reachable point along the same direction and the status is ``"clamped"``; never NaN.
    Joint limits are not enforced here.
    """
    p = check_vector("p_base", p_base, 3)
    if knee not in KNEE_BRANCHES:
        raise ValueError(f"knee: expected one of {KNEE_BRANCHES}, got {knee!r}")
    sx, sy = leg_signs(leg)
    if knee == KNEE_DEFAULT:
        knee_sign = -1.0 if sx > 0 else 1.0
    else:
        knee_sign = -1.0 if knee == KNEE_NEGATIVE else 1.0
    clamped = False

    r = p - hip_position(leg)
    y_lat = sy * LATERAL_OFFSET
    # HAA: (r_y, r_z) = Rx(q1) (y_lat, u_z) with u_z = -sqrt(r_y^2 + r_z^2 - d^2).
    rho2 = r[1] ** 2 + r[2] ** 2
    if rho2 < LATERAL_OFFSET**2:
        clamped = True
        u_z = 0.0
    else:
        u_z = -np.sqrt(rho2 - LATERAL_OFFSET**2)
    if rho2 > 0.0:
        q1 = _wrap(np.arctan2(r[2], r[1]) - np.arctan2(u_z, y_lat))
    else:
        q1 = 0.0
    # Planar 2-link: a = l2 s2 + l3 s23 = -u_x, b = l2 c2 + l3 c23 = -u_z.
    a, b = -r[0], -u_z
    reach2 = a * a + b * b
    max_reach = (THIGH_LENGTH + SHANK_LENGTH) * (1.0 - _REACH_MARGIN)
    if reach2 > max_reach**2:
        clamped = True
        scale = max_reach / np.sqrt(reach2)
        a, b, reach2 = a * scale, b * scale, max_reach**2
    cos_q3 = (reach2 - THIGH_LENGTH**2 - SHANK_LENGTH**2) / (2.0 * THIGH_LENGTH * SHANK_LENGTH)
    q3 = knee_sign * np.arccos(np.clip(cos_q3, -1.0, 1.0))
    q2 = _wrap(
        np.arctan2(a, b)
        - np.arctan2(SHANK_LENGTH * np.sin(q3), THIGH_LENGTH + SHANK_LENGTH * np.cos(q3))
    )
    q = np.array([q1, q2, q3])
    residual = float(np.linalg.norm(foot_position(leg, q) - p))
    return IkResult(q=q, status=IK_CLAMPED if clamped else IK_OK, residual=residual)


# ---------------------------------------------------------------------- unchecked fast path
# Closed-form scalar versions of the functions above for the per-tick hot loop
# (solo_swing.whole_body_ik): plain floats and tuples, math.sin/cos, no validation. The caller
# has validated the inputs. Vectors are 3-tuples, matrices row-major 9-tuples, base_link.
Vec3 = tuple[float, float, float]
Mat3 = tuple[float, float, float, float, float, float, float, float, float]


def _leg_geometry(
    leg: int, q1: float, q2: float, q3: float, dq: Vec3 | None = None
) -> tuple[Vec3, Mat3, Vec3 | None]:
    """(foot position p (3,) m, Jacobian J (3, 3) row-major m/rad, dJ/dt dq (3,) m/s^2 or
    None) of leg index ``leg`` at joint angles q1..q3 rad; ``dq`` (3,) rad/s for dJ dq.

    Same expressions as :func:`foot_position`, :func:`foot_jacobian` and
    :func:`foot_jacobian_dot` with the rotation Rx(q1) applied by hand."""
    p, jac, terms = _position_jacobian(leg, q1, q2, q3)
    return p, jac, None if dq is None else _jacobian_dot_dq(terms, dq)


_GeometryTerms = tuple[float, float, float, float, float, float, float, float, float, float]


def _position_jacobian(
    leg: int, q1: float, q2: float, q3: float
) -> tuple[Vec3, Mat3, _GeometryTerms]:
    """(p, J, terms) of :func:`_leg_geometry`; ``terms`` are the intermediate values that
    :func:`_jacobian_dot_dq` needs at the same q (so a caller that learns dq only from J does
    not evaluate the trigonometry twice)."""
    sx = 1.0 if LEGS[leg][0] == "F" else -1.0
    sy = 1.0 if LEGS[leg][1] == "L" else -1.0
    s1, c1 = math.sin(q1), math.cos(q1)
    s2, c2 = math.sin(q2), math.cos(q2)
    s23, c23 = math.sin(q2 + q3), math.cos(q2 + q3)
    ux = -THIGH_LENGTH * s2 - SHANK_LENGTH * s23
    uy = sy * LATERAL_OFFSET
    uz = -THIGH_LENGTH * c2 - SHANK_LENGTH * c23
    # Rx u, Rx du2 with du2 = (uz, 0, -ux), Rx du3 with du3 = (-l3 c23, 0, l3 s23).
    ru_y, ru_z = c1 * uy - s1 * uz, s1 * uy + c1 * uz
    p = (sx * HAA_X + ux, sy * HAA_Y + ru_y, ru_z)
    d3x, d3z = -SHANK_LENGTH * c23, SHANK_LENGTH * s23
    # Columns: ex x (Rx u) = (0, -ru_z, ru_y), Rx du2 = (uz, s1 ux, -c1 ux), Rx du3.
    jac = (
        0.0, uz, d3x,
        -ru_z, s1 * ux, -s1 * d3z,
        ru_y, -c1 * ux, c1 * d3z,
    )  # fmt: skip
    return p, jac, (s1, c1, s23, c23, ux, uz, ru_y, ru_z, d3x, d3z)


def _jacobian_dot_dq(terms: _GeometryTerms, dq: Vec3) -> Vec3:
    """dJ/dt dq (3,) m/s^2 from the ``terms`` of :func:`_position_jacobian`, ``dq`` rad/s."""
    s1, c1, s23, c23, ux, uz, ru_y, ru_z, d3x, d3z = terms
    dq1, dq2, dq3 = dq
    # du = du2 dq2 + du3 dq3 (y component 0); d_du2 = (du_z, 0, -du_x);
    # d_du3 = (l3 s23 w23, 0, l3 c23 w23).
    du_x = uz * dq2 + d3x * dq3
    du_z = -ux * dq2 + d3z * dq3
    w23 = dq2 + dq3
    dd3x, dd3z = SHANK_LENGTH * s23 * w23, SHANK_LENGTH * c23 * w23
    # p_dot = (ex x Rx u) dq1 + Rx du; col1 = ex x p_dot.
    pd_y = -ru_z * dq1 - s1 * du_z
    pd_z = ru_y * dq1 + c1 * du_z
    col1 = (0.0, -pd_z, pd_y)
    # col2 = dq1 (ex x Rx du2) + Rx d_du2; ex x (Rx du2) = (0, c1 ux, s1 ux).
    col2 = (du_z, dq1 * c1 * ux + s1 * du_x, dq1 * s1 * ux - c1 * du_x)
    # col3 = dq1 (ex x Rx du3) + Rx d_du3; ex x (Rx du3) = (0, -c1 d3z, -s1 d3z).
    col3 = (dd3x, -dq1 * c1 * d3z - s1 * dd3z, -dq1 * s1 * d3z + c1 * dd3z)
    return (
        col1[0] * dq1 + col2[0] * dq2 + col3[0] * dq3,
        col1[1] * dq1 + col2[1] * dq2 + col3[1] * dq3,
        col1[2] * dq1 + col2[2] * dq2 + col3[2] * dq3,
    )


def _wrap_scalar(angle: float) -> float:
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


def _inverse_kinematics_unchecked(leg: int, p: Vec3, knee: str) -> tuple[Vec3, bool]:
    """((q1, q2, q3) rad, clamped) for target ``p`` (3,) m in base_link; the math of
    :func:`inverse_kinematics` on scalars (``knee`` already validated)."""
    sx = 1.0 if LEGS[leg][0] == "F" else -1.0
    sy = 1.0 if LEGS[leg][1] == "L" else -1.0
    if knee == KNEE_DEFAULT:
        knee_sign = -1.0 if sx > 0 else 1.0
    else:
        knee_sign = -1.0 if knee == KNEE_NEGATIVE else 1.0
    clamped = False
    r_x, r_y, r_z = p[0] - sx * HAA_X, p[1] - sy * HAA_Y, p[2]
    y_lat = sy * LATERAL_OFFSET
    rho2 = r_y**2 + r_z**2
    if rho2 < LATERAL_OFFSET**2:
        clamped = True
        u_z = 0.0
    else:
        u_z = -math.sqrt(rho2 - LATERAL_OFFSET**2)
    q1 = _wrap_scalar(math.atan2(r_z, r_y) - math.atan2(u_z, y_lat)) if rho2 > 0.0 else 0.0
    a, b = -r_x, -u_z
    reach2 = a * a + b * b
    max_reach = (THIGH_LENGTH + SHANK_LENGTH) * (1.0 - _REACH_MARGIN)
    if reach2 > max_reach**2:
        clamped = True
        scale = max_reach / math.sqrt(reach2)
        a, b, reach2 = a * scale, b * scale, max_reach**2
    cos_q3 = (reach2 - THIGH_LENGTH**2 - SHANK_LENGTH**2) / (2.0 * THIGH_LENGTH * SHANK_LENGTH)
    q3 = knee_sign * math.acos(min(max(cos_q3, -1.0), 1.0))
    q2 = _wrap_scalar(
        math.atan2(a, b)
        - math.atan2(SHANK_LENGTH * math.sin(q3), THIGH_LENGTH + SHANK_LENGTH * math.cos(q3))
    )
    return (q1, q2, q3), clamped


N_LEGS = len(LEGS)
_HIPS = np.array([hip_position(i) for i in range(N_LEGS)])  # (4, 3) m, HAA origins, base_link
_LATERAL = tuple(leg_signs(i)[1] * LATERAL_OFFSET for i in range(N_LEGS))  # m, sy d per leg


def all_foot_positions(q12: np.ndarray) -> np.ndarray:
    """(4, 3) foot ball centres in base_link, metres, for the 12 joint angles (rad).

    The values of :func:`foot_position` per leg, ``hip + Rx(q1) u``, evaluated for the four
    legs at once: ``u`` in Python floats with the same operations as :func:`_sagittal`, and the
    four ``Rx(q1) u`` as one stacked (4, 3, 3) @ (4, 3, 1) product (numpy evaluates it as the
    four separate products). It runs every control tick in the gait and swing nodes, where four
    calls' small arrays cost more than the arithmetic.
    """
    q = check_vector("q12", q12, 12).tolist()
    rotations: list[float] = []  # row-major Rx(q1) per leg
    sagittal: list[float] = []  # u per leg
    for leg in range(N_LEGS):
        q1, q2, q3 = q[3 * leg : 3 * leg + 3]
        c1, s1 = math.cos(q1), math.sin(q1)
        rotations += (1.0, 0.0, 0.0, 0.0, c1, -s1, 0.0, s1, c1)
        s2, c2 = math.sin(q2), math.cos(q2)
        s23, c23 = math.sin(q2 + q3), math.cos(q2 + q3)
        sagittal += (
            -THIGH_LENGTH * s2 - SHANK_LENGTH * s23,
            _LATERAL[leg],
            -THIGH_LENGTH * c2 - SHANK_LENGTH * c23,
        )
    rotated = np.array(rotations).reshape(N_LEGS, 3, 3) @ np.array(sagittal).reshape(N_LEGS, 3, 1)
    return _HIPS + rotated[:, :, 0]


def all_foot_jacobians(q12: np.ndarray) -> np.ndarray:
    """(4, 3, 3) per-leg foot Jacobians in base_link, metres per rad."""
    q = check_vector("q12", q12, 12)
    return np.stack([foot_jacobian(i, q[3 * i : 3 * i + 3]) for i in range(4)])
