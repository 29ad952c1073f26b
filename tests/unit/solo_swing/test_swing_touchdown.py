"""Early touchdown: a swing foot that lands before its planned touchdown is held down."""

from __future__ import annotations

import numpy as np
import pytest

from solo_swing.touchdown import EarlyTouchdown, SwingReferences, TouchdownConfig

FOOTHOLD = np.array([[0.2, 0.15, 0.016], [0.2, -0.15, 0.016], [-0.2, 0.15, 0.016],
                     [-0.2, -0.15, 0.016]])  # fmt: skip


def _references(z: float = 0.04) -> SwingReferences:
    position = FOOTHOLD.copy()
    position[:, 2] = z
    velocity = np.tile([0.3, 0.0, -0.8], (4, 1))
    return SwingReferences(position, velocity, np.tile([0.0, 0.0, 5.0], (4, 1)))


def test_a_foot_on_the_ground_late_in_its_swing_is_held_down_until_touchdown():
    touchdown = EarlyTouchdown()
    swing = np.array([True, False, False, True])
    feet = FOOTHOLD.copy()
    feet[0, 0] += 0.01  # FL landed 1 cm short of its foothold, on the floor
    feet[3, 2] += 0.03  # HR still 3 cm up
    plan = _references()
    out = touchdown.update(swing, np.full(4, 0.8), feet, FOOTHOLD, plan)
    cfg = touchdown.config
    np.testing.assert_allclose(out.position[0], [0.21, 0.15, 0.016 - cfg.press_depth])
    assert np.all(out.velocity[0] == 0.0) and np.all(out.acceleration[0] == 0.0)
    np.testing.assert_array_equal(out.position[3], plan.position[3])  # in the air: the plan's
    np.testing.assert_array_equal(out.velocity[3], plan.velocity[3])
    assert touchdown.landed.tolist() == [True, False, False, False]
    # The plan itself is not modified.
    np.testing.assert_array_equal(plan.position, _references().position)
    # Held where it landed even after the foot bounced up, until the leg leaves swing.
    feet[0, 2] += 0.02
    again = touchdown.update(swing, np.full(4, 0.9), feet, FOOTHOLD, _references(0.02))
    np.testing.assert_allclose(again.position[0], out.position[0])
    after = touchdown.update(~swing, np.zeros(4), feet, FOOTHOLD, _references(0.02))
    assert not touchdown.landed.any()
    np.testing.assert_array_equal(after.position, _references(0.02).position)
    assert touchdown.early_landings == 1


def test_a_low_foot_early_in_its_swing_is_lifting_off_not_landing():
    touchdown = EarlyTouchdown()
    out = touchdown.update(np.ones(4, bool), np.full(4, 0.1), FOOTHOLD, FOOTHOLD, _references())
    np.testing.assert_array_equal(out.position, _references().position)
    assert not touchdown.landed.any()


def test_without_early_landings_the_references_pass_through_untouched():
    touchdown = EarlyTouchdown()
    plan = _references()
    feet = FOOTHOLD + [0.0, 0.0, 0.03]
    out = touchdown.update(np.ones(4, bool), np.full(4, 0.9), feet, FOOTHOLD, plan)
    assert out.position is plan.position and out.velocity is plan.velocity


@pytest.mark.parametrize(
    ("field", "value"), [("min_progress", 1.5), ("height_margin", -0.001), ("press_depth", 0.2)]
)
def test_config_rejects_bad_values_by_name(field, value):
    with pytest.raises(ValueError, match=field):
        TouchdownConfig(**{field: value})


def test_the_feet_are_wanted_only_for_legs_late_in_their_swing_and_not_yet_down():
    touchdown = EarlyTouchdown()
    swing = np.array([True, True, False, False])
    assert not touchdown.wants_feet(swing, np.array([0.2, 0.4, 0.9, 0.9]))
    assert touchdown.wants_feet(swing, np.array([0.2, 0.6, 0.9, 0.9]))
    touchdown.update(swing, np.array([0.2, 0.6, 0.0, 0.0]), FOOTHOLD, FOOTHOLD, _references())
    assert touchdown.landed.tolist() == [False, True, False, False]
    assert not touchdown.wants_feet(swing, np.array([0.2, 0.7, 0.9, 0.9]))  # FR is held
    # Without the feet, a held leg stays held and the others follow the plan.
    out = touchdown.update(swing, np.array([0.3, 0.8, 0.0, 0.0]), None, FOOTHOLD, _references())
    assert touchdown.landed.tolist() == [False, True, False, False]
    np.testing.assert_array_equal(out.position[0], _references().position[0])


def test_after_a_reset_the_next_swing_follows_its_plan():
    """The node resets on a tick with no leg in swing: a leg held at its last landing must not
    stay held through its next swing."""
    touchdown = EarlyTouchdown()
    swing = np.array([True, False, False, False])
    touchdown.update(swing, np.full(4, 0.9), FOOTHOLD, FOOTHOLD, _references())
    assert touchdown.landed[0]
    touchdown.reset()
    assert not touchdown.landed.any()
    lifting = touchdown.update(swing, np.full(4, 0.1), FOOTHOLD, FOOTHOLD, _references())
    np.testing.assert_array_equal(lifting.position, _references().position)
