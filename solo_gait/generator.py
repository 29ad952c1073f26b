"""Gait generator: phase offsets of each leg for a gait template, duty factor and crab angle.

Paper §IV-A, eq. 23. Conventions used throughout ``solo_gait``:

- Leg order ``FL FR HL HR`` (``solo_msgs_py.robot.LEGS``); offsets and phases are in cycles, [0, 1).
- Leg ``i`` has phase ``phi_i = (theta - psi_i) mod 1`` where ``theta`` is the gait's global phase
  and ``psi_i`` its offset. ``phi_i = 0`` is touchdown, ``phi_i = beta`` is lift-off: the leg is in
  stance for ``phi_i in [0, beta)`` and in swing for ``phi_i in [beta, 1)``. A leg with a larger
  offset touches down (and lifts off) later in the cycle.

Templates (offsets FL FR HL HR, nominal duty factor):

- ``stand``: all legs always in stance, duty factor 1 (offsets unused, reported as zero);
- ``walk``: lateral-sequence walk, FL 0, FR 0.5, HL 0.75, HR 0.25, duty 0.75. Footfall order
  FL -> HR -> FR -> HL: each hind leg is followed a quarter cycle later by the front leg of the
  same side (HL at 0.75 then FL at 1.0), which is the lateral sequence of a statically stable walk;
- ``trot``: FL, HR 0; FR, HL 0.5; duty 0.5;
- ``pace``: FL, HL 0; FR, HR 0.5; duty 0.5;
- ``bound``: FL, FR 0; HL, HR 0.5; duty 0.5;
- ``pronk``: all 0; duty 0.5.

``walk`` and ``trot`` are the two anchors of ONE family, the symmetric forward wave gait: their
offsets are a function of the duty factor (eq. 23), so a trot slowed to beta = 0.75 becomes the
walk and vice versa, continuously. The paper writes eq. 23 as

    Psi(beta) = [4((beta - 1/2) Psi(3/4) - (beta - 3/4) Psi(1/2))]_mod i,

which is linear (Lagrange) interpolation through the two anchors: at beta = 1/2 it gives
-4(-1/4) Psi(1/2) = Psi(1/2) and at beta = 3/4 it gives 4(1/4) Psi(3/4) = Psi(3/4). The subscript
``mod i`` is a typo for ``mod 1`` (offsets are fractions of a cycle). The interpolation needs the
anchors without wrap-around between them, which holds for the offsets above (per leg they move by
0, 0, +0.25, +0.25). Outside [0.5, 0.75] beta is CLAMPED: extrapolating past 0.75 would push HL
toward FL (a pace-like pairing at beta = 1), and below 0.5 toward a pronk, neither of which is a
wave gait. So beta < 0.5 gives a flying trot and beta > 0.75 a slow walk (one leg in swing at a
time) — the standard extensions of the two anchors.

The other templates (pace, bound, pronk) have offsets independent of beta.

Crab angle alpha (rad, counter-clockwise, direction of travel relative to the base x axis): the
wave gait is defined for travel along the base x axis ("front" legs lead). For a crab angle the
legs are relabelled as the legs of a robot whose front faces alpha, rounded to the nearest
multiple of 90 degrees: alpha in (-45, 45] deg gives the standard gait, alpha near +90 deg (walking
left) makes HL the "front-left" leg, FL the "front-right", HR the "hind-left" and FR the
"hind-right". This is a permutation, so the offsets are piecewise constant in alpha; the
scheduler rate-limits every offset change, so a change of alpha never makes a phase jump.
alpha = 0 is exactly the standard gait. Footstep directions come from the commanded velocity, not
from alpha.
"""

from __future__ import annotations

import math

import numpy as np

from solo_gait._checks import finite_scalar

N_LEGS = 4
BETA_TROT = 0.5  # duty factor of the trot anchor of the wave family
BETA_WALK = 0.75  # duty factor of the walk anchor of the wave family
STAND = "stand"
WAVE_FAMILY = ("walk", "trot")

# Offsets in cycles, leg order FL FR HL HR.
TEMPLATE_OFFSETS: dict[str, tuple[float, float, float, float]] = {
    "stand": (0.0, 0.0, 0.0, 0.0),
    "walk": (0.0, 0.5, 0.75, 0.25),
    "trot": (0.0, 0.5, 0.5, 0.0),
    "pace": (0.0, 0.5, 0.0, 0.5),
    "bound": (0.0, 0.0, 0.5, 0.5),
    "pronk": (0.0, 0.0, 0.0, 0.0),
}
# Duty factor a template starts with when none is given.
NOMINAL_DUTY_FACTOR: dict[str, float] = {
    "stand": 1.0,
    "walk": BETA_WALK,
    "trot": BETA_TROT,
    "pace": 0.5,
    "bound": 0.5,
    "pronk": 0.5,
}
GAIT_TEMPLATES: tuple[str, ...] = tuple(TEMPLATE_OFFSETS)

QUARTER_TURN = 0.5 * math.pi  # rad
# CRAB_PERMUTATIONS[k][i]: index of the standard-gait leg whose offset actual leg i takes when
# the travel direction is rotated by k quarter turns counter-clockwise.
# k = 1 (travel +y): front-left = HL, front-right = FL, hind-left = HR, hind-right = FR,
# so FL takes FR's offset, FR takes HR's, HL takes FL's, HR takes HL's.
_ROTATE_QUARTER = (1, 3, 0, 2)


def _compose(perm: tuple[int, ...], times: int) -> tuple[int, ...]:
    result = tuple(range(N_LEGS))
    for _ in range(times):
        result = tuple(result[perm[i]] for i in range(N_LEGS))
    return result


CRAB_PERMUTATIONS: tuple[tuple[int, ...], ...] = tuple(
    _compose(_ROTATE_QUARTER, k) for k in range(4)
)


def crab_sector(crab_angle: float) -> int:
    """Number of counter-clockwise quarter turns (0..3) nearest to ``crab_angle`` (rad).

    Sector 0 is (-45, 45] deg, 1 is (45, 135], 2 the back, 3 is (-135, -45].
    """
    a = finite_scalar(crab_angle, "crab_angle")
    # ceil(x - 0.5) rounds to nearest with ties going down, so +45 deg stays in sector 0.
    return int(math.ceil(a / QUARTER_TURN - 0.5)) % 4


def wave_offsets(duty_factor: float) -> np.ndarray:
    """(4,) offsets [cycles] of the symmetric forward wave gait at ``duty_factor`` (eq. 23).

    Linear interpolation between the trot (beta = 0.5) and walk (beta = 0.75) anchors; beta is
    clamped to [0.5, 0.75] (see the module docstring).
    """
    beta = finite_scalar(duty_factor, "duty_factor")
    beta = min(max(beta, BETA_TROT), BETA_WALK)
    psi_trot = np.array(TEMPLATE_OFFSETS["trot"])
    psi_walk = np.array(TEMPLATE_OFFSETS["walk"])
    span = BETA_WALK - BETA_TROT  # 1/4, hence the factor 4 of eq. 23
    psi = ((beta - BETA_TROT) * psi_walk - (beta - BETA_WALK) * psi_trot) / span
    return np.mod(psi, 1.0)


def phase_offsets(gait: str, duty_factor: float, crab_angle: float = 0.0) -> np.ndarray:
    """(4,) phase offsets Psi_i(alpha, beta) [cycles, in [0, 1)], leg order FL FR HL HR.

    ``gait``: template name (``GAIT_TEMPLATES``); ``duty_factor``: beta in (0, 1];
    ``crab_angle``: alpha [rad]. Raises ValueError naming the argument on bad input.
    """
    if gait not in TEMPLATE_OFFSETS:
        raise ValueError(f"gait must be one of {GAIT_TEMPLATES}, got {gait!r}")
    beta = finite_scalar(duty_factor, "duty_factor")
    if not 0.0 < beta <= 1.0:
        raise ValueError(f"duty_factor must be in (0, 1], got {beta}")
    if gait in WAVE_FAMILY:
        standard = wave_offsets(beta)
    else:
        standard = np.array(TEMPLATE_OFFSETS[gait])
    perm = CRAB_PERMUTATIONS[crab_sector(crab_angle)]
    return np.mod(standard[list(perm)], 1.0)
