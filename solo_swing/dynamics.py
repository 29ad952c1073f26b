"""Fixed-base dynamics of one Solo-12 leg, linear in its inertial parameters (paper §III-D).

    tau = M(q) ddq + C(q, dq) dq + G(q)          (eq. 22 with no foot force)

for the 3-DoF chain HAA (axis x) -> HFE (axis y) -> KFE (axis y) with the base held fixed.
The paper's closed forms (eq. 19-21) are a planar simplification with typos (its C does not
satisfy the skew property, G has sign/offset errors, M12 = M13 = 0 ignores the lateral
offsets and the products of inertia); this module computes the exact terms numerically.

Method (spatial vectors, Featherstone notation, angular part first, every quantity in
``base_link`` at the base origin). Joint ``i`` has the screw ``S_i = [w_i; o_i x w_i]``
(axis ``w_i`` through the point ``o_i``). Link ``k`` has the spatial inertia
``I_k(q)``, linear in its 10 standard parameters. Then

- ``M_ij = sum_{k >= max(i,j)} S_i^T I_k S_j`` (+ rotor armature on the diagonal);
- moving joint ``l`` rotates every screw and inertia beyond it rigidly, so
  ``dM_ij/dq_l = -sum_k [i < l <= k] (S_l x S_i)^T I_k S_j + (i <-> j)``;
- ``C`` from the Christoffel symbols of the first kind,
  ``C_ij = sum_l 1/2 (dM_ij/dq_l + dM_il/dq_j - dM_jl/dq_i) dq_l``, hence ``dM/dt - 2C``
  is skew-symmetric;
- ``G_i = sum_{k >= i} S_i^T I_k a_g`` with ``a_g = [0; -g_base]`` (gravity as an upward
  acceleration of the fixed base; ``g_base`` is the gravity vector in ``base_link``,
  ``(0, 0, -9.81)`` for a level base, ``R^T (0, 0, -9.81)`` for a base with orientation R).

Because every term is linear in the parameters, the same code gives the Slotine-Li
regressor ``Y(q, dq, dq_r, ddq_r)`` with ``Y theta = M_links ddq_r + C(q, dq) dq_r + G``
(the rotor armature is a known constant outside ``theta``: its torque is
``armature * ddq_r``). With ``dq_r = dq`` and ``ddq_r = ddq`` this is the ordinary
inverse-dynamics regressor.

Parameters ``theta`` (30,): for the links shoulder, upper leg, lower leg (the foot ball is
rigidly attached and lumped into the lower leg, as pinocchio does with the URDF), each
``[m, m c_x, m c_y, m c_z, I_xx, I_xy, I_yy, I_xz, I_yz, I_zz]`` in the link (joint) frame,
rotational inertia about the joint origin (pinocchio's ``Inertia.toDynamicParameters``
order). Units kg, kg m, kg m^2. The paper's ``alpha = (I1, I2, I3)`` are the link inertias
about their own joint axes: ``I_xx`` of the shoulder and ``I_yy`` of upper and lower leg
(:data:`AXIS_INERTIA_INDICES`).

The per-tick controller does not form the 30 per-parameter matrices: it uses the
closed-form regressor ``LegDynamics._regressor_fast`` (derivation in its docstring) and
``LegDynamics._mass_fast``, regression-tested against :meth:`LegDynamics.regressor` and
:meth:`LegDynamics.mass_matrix`, which keep the basis path above.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

from solo_msgs_py.robot import GRAVITY, LEGS, ROTOR_ARMATURE, load_pinocchio_model
from solo_swing.kinematics import (
    HAA_TO_HFE_Y,
    HFE_TO_KFE_Y,
    THIGH_LENGTH,
    check_vector,
    hip_position,
    leg_index,
    leg_signs,
)

N_JOINTS = 3
N_LINKS = 3
PARAMS_PER_LINK = 10
N_PARAMS = N_LINKS * PARAMS_PER_LINK  # 30
LINK_NAMES: tuple[str, ...] = ("shoulder", "upper_leg", "lower_leg")
PARAM_SUFFIXES: tuple[str, ...] = (
    "m",
    "mcx",
    "mcy",
    "mcz",
    "Ixx",
    "Ixy",
    "Iyy",
    "Ixz",
    "Iyz",
    "Izz",
)
PARAM_NAMES: tuple[str, ...] = tuple(f"{ln}.{s}" for ln in LINK_NAMES for s in PARAM_SUFFIXES)
# Indices in theta of the link inertias about their own joint axes (paper's I1, I2, I3).
AXIS_INERTIA_INDICES = np.array([4, PARAMS_PER_LINK + 6, 2 * PARAMS_PER_LINK + 6])
# Parameter kinds, used for bounds and scaling by the adaptive law.
MASS_INDICES = np.array([0, 10, 20])
FIRST_MOMENT_INDICES = np.array([i + 10 * k for k in range(N_LINKS) for i in (1, 2, 3)])
DIAGONAL_INERTIA_INDICES = np.array([i + 10 * k for k in range(N_LINKS) for i in (4, 6, 9)])
PRODUCT_INERTIA_INDICES = np.array([i + 10 * k for k in range(N_LINKS) for i in (5, 7, 8)])

GRAVITY_BASE_DEFAULT = np.array([0.0, 0.0, -GRAVITY])  # m/s^2, gravity in a level base_link
_GRAVITY_BASE_DEFAULT_T = tuple(GRAVITY_BASE_DEFAULT.tolist())
_LINK_OF_PARAM = np.repeat(np.arange(N_LINKS), PARAMS_PER_LINK)  # (30,)
_JOINT = np.arange(N_JOINTS)
# _IN_CHAIN[n, i]: joint i moves the link of parameter n (i <= k).
_IN_CHAIN = (_JOINT[None, :] <= _LINK_OF_PARAM[:, None]).astype(float)  # (30, 3)
# _DM_WEIGHT[n, l, i] = [i < l <= k]: joint l moves link k but not the screw of joint i.
_DM_WEIGHT = (
    (_JOINT[None, None, :] < _JOINT[None, :, None])
    & (_JOINT[None, :, None] <= _LINK_OF_PARAM[:, None, None])
).astype(float)  # (30, 3[l], 3[i])


@functools.cache
def _urdf_parameters_cached(leg: int) -> tuple[float, ...]:
    model = load_pinocchio_model()
    values: list[float] = []
    for suffix in ("HAA", "HFE", "KFE"):
        jid = model.getJointId(f"{LEGS[leg]}_{suffix}")
        values.extend(float(v) for v in model.inertias[jid].toDynamicParameters())
    return tuple(values)


def urdf_parameters(leg: int | str) -> np.ndarray:
    """True inertial parameters theta (30,) of a leg from the URDF (see module docstring)."""
    return np.array(_urdf_parameters_cached(leg_index(leg)))


def _skew(v: np.ndarray) -> np.ndarray:
    """[v]x (3, 3) of a 3-vector."""
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def _motion_cross_matrix(screw: np.ndarray) -> np.ndarray:
    """(6, 6) matrix of ``screw x`` for spatial motion vectors (angular part first)."""
    w = _skew(screw[:3])
    out = np.zeros((6, 6))
    out[:3, :3] = w
    out[3:, 3:] = w
    out[3:, :3] = _skew(screw[3:])
    return out


def _unit_spatial_inertias() -> np.ndarray:
    """(10, 6, 6) link-frame spatial inertias [[I_O, [h]x], [[h]x^T, m 1]] of the 10 unit
    parameters (angular part first, about the link origin)."""
    out = np.zeros((PARAMS_PER_LINK, 6, 6))
    eye = np.eye(PARAMS_PER_LINK)
    for n in range(PARAMS_PER_LINK):
        m, hx, hy, hz, ixx, ixy, iyy, ixz, iyz, izz = eye[n]
        h_skew = _skew(np.array([hx, hy, hz]))
        out[n, :3, :3] = [[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]]
        out[n, :3, 3:] = h_skew
        out[n, 3:, :3] = h_skew.T
        out[n, 3:, 3:] = m * np.eye(3)
    return out


_UNIT_SPATIAL = _unit_spatial_inertias()
_UNIT_SPATIAL_ALL = np.tile(_UNIT_SPATIAL, (N_LINKS, 1, 1))  # (30, 6, 6)

# Fast-path constants (see LegDynamics._regressor_fast).
# I(theta_link) flattened: I = (theta_link @ _UNIT_FLAT).reshape(6, 6), (10, 36).
_UNIT_FLAT = _UNIT_SPATIAL.reshape(PARAMS_PER_LINK, 36)


def _regressor_tensor() -> np.ndarray:
    """(42, 60) constant W of :meth:`LegDynamics._regressor_fast`: for 6-vectors c, v, nu,
    ``([c, outer(v, nu).ravel()] @ W).reshape(10, 6)[n]`` is
    ``U_n c - ([v]x^T U_n nu + [nu]x^T U_n v) / 2`` (the second part is bilinear in v, nu:
    its coefficient of v_b nu_c is ``-([e_b]x^T U_n e_c + [e_c]x^T U_n e_b) / 2``)."""
    eye = np.eye(6)
    cross = [_motion_cross_matrix(e) for e in eye]
    out = np.zeros((6 + 36, PARAMS_PER_LINK, 6))
    for n, unit in enumerate(_UNIT_SPATIAL):
        out[:6, n] = unit.T
        for b in range(6):
            for c in range(6):
                out[6 + 6 * b + c, n] = -0.5 * (
                    cross[b].T @ unit @ eye[c] + cross[c].T @ unit @ eye[b]
                )
    return out.reshape(6 + 36, PARAMS_PER_LINK * 6)


_REGRESSOR_TENSOR = _regressor_tensor()
_ZERO6 = (0.0,) * 6
_E_Y = (0.0, 1.0, 0.0, 0.0, 0.0, 0.0)  # unit rotation about y, spatial motion vector


def _base_to_link_motion(rot: np.ndarray, pos: np.ndarray) -> np.ndarray:
    """(6, 6) Plucker transform of a twist from base coordinates (at the base origin) to the
    coordinates of a link frame with orientation ``rot`` and origin ``pos`` in the base."""
    out = np.zeros((6, 6))
    out[:3, :3] = rot.T
    out[3:, 3:] = rot.T
    out[3:, :3] = -rot.T @ _skew(pos)
    return out


MIN_COM_INERTIA_EIGENVALUE = 1e-9  # kg m^2, floor for "physically consistent"


def link_is_physical(link_params: np.ndarray) -> bool:
    """True when 10 link parameters describe a real body: mass > 0 and a positive-definite
    rotational inertia about the centre of mass (so the link's spatial inertia is positive
    definite and M(q) - armature is positive semi-definite at every q)."""
    p = np.asarray(link_params, dtype=float)
    mass = p[0]
    if not mass > 0.0:
        return False
    h = p[1:4]
    i_o = np.array([[p[4], p[5], p[7]], [p[5], p[6], p[8]], [p[7], p[8], p[9]]])
    sh = _skew(h)
    i_com = i_o + sh @ sh / mass  # parallel axis: I_O = I_com - m [c]x [c]x
    return bool(np.linalg.eigvalsh(i_com)[0] >= MIN_COM_INERTIA_EIGENVALUE)


def _gravity_arg(gravity_base: np.ndarray | None) -> np.ndarray | None:
    return None if gravity_base is None else check_vector("gravity_base", gravity_base, 3)


class DynamicsBasis(NamedTuple):
    """Per-parameter dynamics terms at one state, each linear in theta.

    ``mass`` (30, 3, 3): M_links = tensordot(theta, mass, 1) (armature excluded);
    ``coriolis`` (30, 3, 3): C(q, dq) likewise; ``gravity`` (30, 3): G = theta @ gravity.
    """

    mass: np.ndarray
    coriolis: np.ndarray
    gravity: np.ndarray


class LegDynamics:
    """M, C, G and regressor of one leg with the base fixed.

    ``leg``: index 0..3 or name. ``armature``: (3,) or scalar reflected rotor inertia in
    kg m^2 added to the diagonal of M (known, not part of theta). All joint arrays are
    (3,) in [HAA, HFE, KFE] order, rad, rad/s, rad/s^2; torques in Nm.
    """

    def __init__(self, leg: int | str, armature: float | np.ndarray = ROTOR_ARMATURE) -> None:
        self.leg = leg_index(leg)
        arm = np.broadcast_to(np.asarray(armature, dtype=float), (N_JOINTS,)).copy()
        if not np.all(np.isfinite(arm)) or np.any(arm < 0.0):
            raise ValueError(f"armature: must be finite and >= 0, got {armature}")
        self.armature = arm
        _, sy = leg_signs(self.leg)
        self._hip = hip_position(self.leg)
        self._hfe_offset = np.array([0.0, sy * HAA_TO_HFE_Y, 0.0])  # m, in the HAA frame
        self._kfe_offset = np.array([0.0, sy * HFE_TO_KFE_Y, -THIGH_LENGTH])  # m, HFE frame
        # Plain-float copies for the fast path.
        self._hfe_offset_y = sy * HAA_TO_HFE_Y  # m
        self._kfe_offset_y = sy * HFE_TO_KFE_Y  # m
        self._armature_diag = np.diag(self.armature)

    # ------------------------------------------------------------------ basis terms
    def _screws_and_inertias(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Joint screws S (3, 6) and unit-parameter spatial inertias (30, 6, 6)."""
        c1, s1 = np.cos(q[0]), np.sin(q[0])
        rx = np.array([[1.0, 0.0, 0.0], [0.0, c1, -s1], [0.0, s1, c1]])

        def ry(a: float) -> np.ndarray:
            c, s = np.cos(a), np.sin(a)
            return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])

        r_upper = rx @ ry(q[1])
        r_lower = rx @ ry(q[1] + q[2])
        o_haa = self._hip
        o_hfe = o_haa + rx @ self._hfe_offset
        o_kfe = o_hfe + r_upper @ self._kfe_offset
        axes = np.array([[1.0, 0.0, 0.0], rx[:, 1], rx[:, 1]])
        origins = np.array([o_haa, o_hfe, o_kfe])
        moments = np.stack([_skew(o) @ w for o, w in zip(origins, axes, strict=True)])
        screws = np.concatenate([axes, moments], -1)
        # Kinetic energy is frame invariant: I_base = X^T I_link X with X base -> link.
        transforms = np.repeat(
            np.stack(
                [
                    _base_to_link_motion(rx, o_haa),
                    _base_to_link_motion(r_upper, o_hfe),
                    _base_to_link_motion(r_lower, o_kfe),
                ]
            ),
            PARAMS_PER_LINK,
            axis=0,
        )  # (30, 6, 6)
        inertias = np.swapaxes(transforms, 1, 2) @ _UNIT_SPATIAL_ALL @ transforms
        return screws, inertias

    def _basis(
        self, q: np.ndarray, gravity_base: np.ndarray | None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Per-parameter M (30, 3, 3), dM/dq (30, 3[l], 3[i], 3[j]) and G (30, 3)."""
        screws, inertias = self._screws_and_inertias(q)
        in_chain = _IN_CHAIN
        s_masked = screws[None, :, :] * in_chain[:, :, None]  # (30, 3, 6)
        i_s = inertias @ np.swapaxes(s_masked, 1, 2)  # (30, 6, 3)
        m_basis = s_masked @ i_s
        # cross[l, i] = S_l x S_i; weight [i < l <= k].
        crm = np.stack([_motion_cross_matrix(screw) for screw in screws])  # (3, 6, 6)
        cross = np.swapaxes(crm @ screws.T, 1, 2)  # (3, 3, 6)
        cross_i_s = (cross.reshape(9, 6) @ i_s).reshape(-1, 3, 3, 3)  # (30, 3[l], 3[i], 3[j])
        b = -_DM_WEIGHT[:, :, :, None] * cross_i_s
        dm_basis = b + np.swapaxes(b, -1, -2)
        g_vec = GRAVITY_BASE_DEFAULT if gravity_base is None else gravity_base
        a_g = np.concatenate([np.zeros(3), -g_vec])
        g_basis = s_masked @ (inertias @ a_g)[:, :, None]
        return m_basis, dm_basis, g_basis[:, :, 0]

    @staticmethod
    def _christoffel(dm_basis: np.ndarray, dq: np.ndarray) -> np.ndarray:
        """Per-parameter Coriolis matrices (30, 3, 3) from dM/dq (Christoffel symbols)."""
        # dm_basis[n, l, i, j] = dM_ij / dq_l.
        d_dot = np.tensordot(dm_basis, dq, axes=([1], [0]))  # sum_l dM_ij/dq_l dq_l
        d_last = dm_basis @ dq  # [n, a, b] = sum_l dM_bl/dq_a dq_l
        return 0.5 * (d_dot + np.swapaxes(d_last, 1, 2) - d_last)

    # ------------------------------------------------------------------ fast path
    def _link_terms(
        self,
        q: Sequence[float],
        dq: Sequence[float],
        dq_r: Sequence[float],
        gravity_base: Sequence[float] | None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """(link screws (3[k], 6, 3[i]), bias a_g - D/2 (3[k], 6)) in link coordinates,
        closed form (see :meth:`_regressor_fast` for a_g and D).

        Column i of link k is X_k S_i, the motion of joint i in the frame of link k (zero
        for i > k). With ``a``, ``b`` the signed HAA->HFE and HFE->KFE y offsets and ``l2``
        the thigh: link 0: S_0 = (e_x, 0); link 1: S_0 = (Ry(q2)^T e_x, Ry(q2)^T (0, 0, a)),
        S_1 = (e_y, 0); link 2: S_0 = (Ry(q23)^T e_x, Ry(q23)^T (0, l2 c2, a + b)),
        S_1 = (e_y, -Ry(q3)^T (l2, 0, 0)), S_2 = (e_y, 0). a_g = X_k [0; -g_base] is
        gravity as an upward acceleration. Regression-tested against the Plucker
        transforms of :meth:`_screws_and_inertias`.
        """
        q1, q2, q3 = q
        c1, s1 = math.cos(q1), math.sin(q1)
        c2, s2 = math.cos(q2), math.sin(q2)
        c3, s3 = math.cos(q3), math.sin(q3)
        c23, s23 = math.cos(q2 + q3), math.sin(q2 + q3)
        a = self._hfe_offset_y
        ab = a + self._kfe_offset_y
        l2 = THIGH_LENGTH
        # Link 1: S_0 = (c2, 0, s2; u1). Link 2: S_0 = (w2; u2), S_1 = (e_y; p).
        u1x, u1z = -s2 * a, c2 * a
        w2x, w2z = c23, s23
        u2x, u2y, u2z = -s23 * ab, c2 * l2, c23 * ab
        px, pz = -c3 * l2, -s3 * l2
        # Rows S_0, S_1, S_2 of each link, from one flat list (cheaper than nested lists).
        screws = np.array([
            1.0, 0.0, 0.0, 0.0, 0.0, 0.0, *_ZERO6, *_ZERO6,
            c2, 0.0, s2, u1x, 0.0, u1z, *_E_Y, *_ZERO6,
            w2x, 0.0, w2z, u2x, u2y, u2z, 0.0, 1.0, 0.0, px, 0.0, pz, *_E_Y,
        ]).reshape(N_LINKS, N_JOINTS, 6).transpose(0, 2, 1)  # fmt: skip
        # D_k = sum_{j<l<=k} k_lj S_l x S_j with k_lj = dq_l dq_r_j + dq_r_l dq_j:
        # D_1 = k10 e_y x S_0, D_2 = k10 S_1 x S_0 + e_y x (k20 S_0 + k21 S_1), where
        # (e_y; p) x (w; u) = (e_y x w; e_y x u + p x w) and e_y x (x, y, z) = (z, 0, -x).
        d0, d1, d2 = dq
        r0, r1, r2 = dq_r
        k10, k20, k21 = d1 * r0 + r1 * d0, d2 * r0 + r2 * d0, d2 * r1 + r2 * d1
        m_wx, m_wz = k20 * w2x, k20 * w2z  # angular part of k20 S_0 + k21 S_1: (m_wx, k21, m_wz)
        m_ux, m_uz = k20 * u2x + k21 * px, k20 * u2z + k21 * pz
        p_x_w2_y = pz * w2x - px * w2z  # y of p x w2 (its x and z are zero)
        d_1 = (k10 * s2, -k10 * c2, k10 * u1z, -k10 * u1x)
        d_2 = (
            k10 * w2z + m_wz,
            -k10 * w2x - m_wx,
            k10 * u2z + m_uz,
            k10 * p_x_w2_y,
            -k10 * u2x - m_ux,
        )
        g0, g1, g2 = _GRAVITY_BASE_DEFAULT_T if gravity_base is None else gravity_base
        # -g in the shoulder frame (Rx(q1)^T), then Ry(q)^T for upper and lower leg.
        gx0, gx1, gx2 = -g0, -c1 * g1 - s1 * g2, s1 * g1 - c1 * g2
        bias = np.array([
            0.0, 0.0, 0.0, gx0, gx1, gx2,
            -0.5 * d_1[0], 0.0, -0.5 * d_1[1],
            c2 * gx0 - s2 * gx2 - 0.5 * d_1[2], gx1, s2 * gx0 + c2 * gx2 - 0.5 * d_1[3],
            -0.5 * d_2[0], 0.0, -0.5 * d_2[1],
            c23 * gx0 - s23 * gx2 - 0.5 * d_2[2], gx1 - 0.5 * d_2[3],
            s23 * gx0 + c23 * gx2 - 0.5 * d_2[4],
        ]).reshape(N_LINKS, 6)  # fmt: skip
        return screws, bias

    def _regressor_fast(
        self,
        q: Sequence[float],
        dq: Sequence[float],
        dq_r: Sequence[float],
        ddq_r: Sequence[float],
        gravity_base: Sequence[float] | None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """(Y (3, 30), link screws (3[k], 6, 3[i])) without validation; Y as :meth:`regressor`.
        The joint vectors are 3-sequences of floats (lists on the per-tick path, or arrays).

        The link screws (:meth:`_link_terms`) are the input of :meth:`_mass_fast`.
        Derivation (any coordinates; v_k, nu_k, alpha_k the sums over joints j <= k of
        S_j dq_j, S_j dq_r_j, S_j ddq_r_j; ``x`` the spatial motion cross product, [a]x its
        matrix; I_k(theta) = sum_n theta_kn U_n with the unit inertias U_n): with
        dM_ij/dq_l = -sum_{k} ([i<l<=k] (S_l x S_i)^T I_k S_j + [j<l<=k] S_i^T I_k (S_l x S_j))
        the Christoffel sum C(q, dq) dq_r collapses, for i <= k, to

            Y_{i,k,n} = S_i^T w_kn,
            w_kn = U_n (alpha_k - D_k / 2 + a_g) - ([v_k]x^T U_n nu_k + [nu_k]x^T U_n v_k) / 2,
            D_k = sum_{j < l <= k} (dq_l dq_r_j + dq_r_l dq_j) S_l x S_j,

        so the 30 per-parameter matrices of :meth:`_basis` are never formed. Everything of
        link k is evaluated in link-k coordinates, where U_n is constant (the cross product
        commutes with Plucker transforms). Equal to the basis path to rounding
        (regression-tested).
        """
        screws, bias = self._link_terms(q, dq, dq_r, gravity_base)
        # (3[k], 3, 6): v_k, nu_k, alpha_k in link-k coordinates.
        rates = np.array([dq, dq_r, ddq_r]) @ screws.transpose(0, 2, 1)
        # w_k (10, 6) in one product with the constant tensor (see _regressor_tensor), for
        # c_k = alpha_k - D_k / 2 + a_g: a handful of numpy calls instead of one per term.
        v_nu = rates[:, 0, :, None] * rates[:, 1, None, :]  # (3[k], 6, 6) outer(v_k, nu_k)
        features = np.concatenate([rates[:, 2] + bias, v_nu.reshape(N_LINKS, 36)], axis=1)
        w = (features @ _REGRESSOR_TENSOR).reshape(N_LINKS, PARAMS_PER_LINK, 6)
        y = w @ screws  # (3[k], 10, 3[i]), zero for i > k (zero screw column)
        return y.transpose(2, 0, 1).reshape(N_JOINTS, N_PARAMS), screws

    def _mass_fast(self, link_screws: np.ndarray, theta: np.ndarray) -> np.ndarray:
        """M(q) (3, 3) kg m^2, armature included, from the link screws of
        :meth:`_regressor_fast` at the same q: sum_k (X_k S)^T I_k(theta) (X_k S)."""
        inertia = (theta.reshape(N_LINKS, PARAMS_PER_LINK) @ _UNIT_FLAT).reshape(N_LINKS, 6, 6)
        mass = (np.swapaxes(link_screws, 1, 2) @ inertia @ link_screws).sum(axis=0)
        return mass + self._armature_diag

    # ------------------------------------------------------------------ public API
    def basis(
        self, q: np.ndarray, dq: np.ndarray, gravity_base: np.ndarray | None = None
    ) -> DynamicsBasis:
        """Per-parameter M, C(q, dq), G (see :class:`DynamicsBasis`); one evaluation serves
        both the model terms and the regressor."""
        q = check_vector("q", q, N_JOINTS)
        dq = check_vector("dq", dq, N_JOINTS)
        m_basis, dm_basis, g_basis = self._basis(q, _gravity_arg(gravity_base))
        return DynamicsBasis(m_basis, self._christoffel(dm_basis, dq), g_basis)

    def mass_matrix(self, q: np.ndarray, theta: np.ndarray) -> np.ndarray:
        """M(q) (3, 3) kg m^2, armature included."""
        q = check_vector("q", q, N_JOINTS)
        theta = check_vector("theta", theta, N_PARAMS)
        m_basis, _, _ = self._basis(q, None)
        return np.tensordot(theta, m_basis, 1) + np.diag(self.armature)

    def mass_matrix_dot(self, q: np.ndarray, dq: np.ndarray, theta: np.ndarray) -> np.ndarray:
        """dM/dt (3, 3) kg m^2/s along the joint velocity ``dq``."""
        q = check_vector("q", q, N_JOINTS)
        dq = check_vector("dq", dq, N_JOINTS)
        theta = check_vector("theta", theta, N_PARAMS)
        _, dm_basis, _ = self._basis(q, None)
        return np.einsum("n,nlij,l->ij", theta, dm_basis, dq)

    def coriolis_matrix(self, q: np.ndarray, dq: np.ndarray, theta: np.ndarray) -> np.ndarray:
        """C(q, dq) (3, 3) kg m^2/s from Christoffel symbols (dM/dt - 2C skew-symmetric)."""
        q = check_vector("q", q, N_JOINTS)
        dq = check_vector("dq", dq, N_JOINTS)
        theta = check_vector("theta", theta, N_PARAMS)
        _, dm_basis, _ = self._basis(q, None)
        return np.tensordot(theta, self._christoffel(dm_basis, dq), 1)

    def gravity(
        self, q: np.ndarray, theta: np.ndarray, gravity_base: np.ndarray | None = None
    ) -> np.ndarray:
        """G(q) (3,) Nm, the torque that holds the leg still against gravity.

        ``gravity_base``: (3,) gravity acceleration in base_link, m/s^2; default level base.
        """
        q = check_vector("q", q, N_JOINTS)
        theta = check_vector("theta", theta, N_PARAMS)
        _, _, g_basis = self._basis(q, _gravity_arg(gravity_base))
        return theta @ g_basis

    def terms(
        self,
        q: np.ndarray,
        dq: np.ndarray,
        theta: np.ndarray,
        gravity_base: np.ndarray | None = None,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(M (3, 3), C (3, 3), G (3,)) in one evaluation; units as the single getters."""
        q = check_vector("q", q, N_JOINTS)
        dq = check_vector("dq", dq, N_JOINTS)
        theta = check_vector("theta", theta, N_PARAMS)
        m_basis, dm_basis, g_basis = self._basis(q, _gravity_arg(gravity_base))
        mass = np.tensordot(theta, m_basis, 1) + np.diag(self.armature)
        coriolis = np.tensordot(theta, self._christoffel(dm_basis, dq), 1)
        return mass, coriolis, theta @ g_basis

    def inverse_dynamics(
        self, q: np.ndarray, dq: np.ndarray, ddq: np.ndarray, theta: np.ndarray
    ) -> np.ndarray:
        """tau = M ddq + C dq + G (3,) Nm."""
        ddq = check_vector("ddq", ddq, N_JOINTS)
        mass, coriolis, grav = self.terms(q, dq, theta)
        return mass @ ddq + coriolis @ np.asarray(dq, dtype=float) + grav

    def regressor(
        self,
        q: np.ndarray,
        dq: np.ndarray,
        dq_r: np.ndarray,
        ddq_r: np.ndarray,
        gravity_base: np.ndarray | None = None,
    ) -> np.ndarray:
        """Y (3, 30) with ``Y theta + armature * ddq_r = M ddq_r + C(q, dq) dq_r + G``.

        ``dq_r``, ``ddq_r``: (3,) reference velocity/acceleration (Slotine-Li); pass
        ``dq_r = dq`` and ``ddq_r = ddq`` for the inverse-dynamics regressor. Units: Y theta
        is in Nm. ``gravity_base``: as in :meth:`gravity`.
        """
        q = check_vector("q", q, N_JOINTS)
        dq = check_vector("dq", dq, N_JOINTS)
        dq_r = check_vector("dq_r", dq_r, N_JOINTS)
        ddq_r = check_vector("ddq_r", ddq_r, N_JOINTS)
        m_basis, dm_basis, g_basis = self._basis(q, _gravity_arg(gravity_base))
        c_basis = self._christoffel(dm_basis, dq)
        return (m_basis @ ddq_r + c_basis @ dq_r + g_basis).T
