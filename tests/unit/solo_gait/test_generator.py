"""Tests of the gait generator (phase offsets, eq. 23)."""

import math

import numpy as np
import pytest

from solo_gait.generator import (
    CRAB_PERMUTATIONS,
    GAIT_TEMPLATES,
    TEMPLATE_OFFSETS,
    crab_sector,
    phase_offsets,
    wave_offsets,
)


def circ(a, b):
    """Circular distance in cycles."""
    return np.abs(np.mod(np.asarray(a) - np.asarray(b) + 0.5, 1.0) - 0.5)


@pytest.mark.parametrize("gait", ["walk", "trot"])
@pytest.mark.parametrize(("beta", "anchor"), [(0.5, "trot"), (0.75, "walk")])
def test_wave_family_hits_the_templates(gait, beta, anchor):
    np.testing.assert_allclose(phase_offsets(gait, beta), TEMPLATE_OFFSETS[anchor], atol=1e-12)


def test_matches_eq23_with_mod_one():
    # The paper's formula (with mod 1 for the typo "mod i") is Lagrange interpolation.
    psi_half = np.array(TEMPLATE_OFFSETS["trot"])
    psi_3q = np.array(TEMPLATE_OFFSETS["walk"])
    for beta in np.linspace(0.5, 0.75, 26):
        eq23 = np.mod(4.0 * ((beta - 0.5) * psi_3q - (beta - 0.75) * psi_half), 1.0)
        np.testing.assert_allclose(wave_offsets(beta), eq23, atol=1e-12)


def test_continuous_in_beta():
    betas = np.linspace(0.01, 1.0, 2000)
    offsets = np.array([phase_offsets("trot", b) for b in betas])
    quotient = circ(offsets[1:], offsets[:-1]) / np.diff(betas)[:, None]
    # slope of the interpolation is |Psi(3/4) - Psi(1/2)| / 0.25 = 1 cycle per unit beta
    assert np.max(quotient) <= 1.0 + 1e-6


@pytest.mark.parametrize(("beta", "anchor"), [(0.3, "trot"), (0.45, "trot"), (0.9, "walk")])
def test_clamped_outside_the_anchors(beta, anchor):
    np.testing.assert_allclose(phase_offsets("trot", beta), TEMPLATE_OFFSETS[anchor], atol=1e-12)


def test_walk_is_lateral_sequence():
    psi = phase_offsets("walk", 0.75)
    order = [("FL", "FR", "HL", "HR")[i] for i in np.argsort(psi)]
    assert order == ["FL", "HR", "FR", "HL"]


@pytest.mark.parametrize("gait", ["pace", "bound", "pronk"])
def test_fixed_templates_ignore_beta(gait):
    for beta in (0.2, 0.5, 0.8):
        np.testing.assert_allclose(phase_offsets(gait, beta), TEMPLATE_OFFSETS[gait])


@pytest.mark.parametrize("gait", GAIT_TEMPLATES)
@pytest.mark.parametrize("alpha", [0.0, 0.3, -0.7])
def test_small_crab_angle_is_standard(gait, alpha):
    beta = 1.0 if gait == "stand" else 0.6
    np.testing.assert_allclose(phase_offsets(gait, beta, alpha), phase_offsets(gait, beta))


def test_crab_left_relabels_legs():
    # Walking left: HL is the front-left leg, FL front-right, HR hind-left, FR hind-right.
    psi = phase_offsets("walk", 0.75, 0.5 * math.pi)
    std = dict(zip(("FL", "FR", "HL", "HR"), TEMPLATE_OFFSETS["walk"], strict=True))
    expected = [std["FR"], std["HR"], std["FL"], std["HL"]]
    np.testing.assert_allclose(psi, expected)


def test_crab_permutations_are_a_rotation_group():
    for perm in CRAB_PERMUTATIONS:
        assert sorted(perm) == [0, 1, 2, 3]
    assert [crab_sector(a) for a in (0.0, math.pi / 2, math.pi, -math.pi / 2, -math.pi)] == [
        0,
        1,
        2,
        3,
        2,
    ]


@pytest.mark.parametrize(
    ("args", "match"),
    [
        (("gallop", 0.5), "gait"),
        (("trot", 0.0), "duty_factor"),
        (("trot", 1.2), "duty_factor"),
        (("trot", float("nan")), "duty_factor"),
        (("trot", 0.5, float("inf")), "crab_angle"),
    ],
)
def test_bad_input(args, match):
    with pytest.raises(ValueError, match=match):
        phase_offsets(*args)
