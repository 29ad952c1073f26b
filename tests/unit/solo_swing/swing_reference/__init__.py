"""Frozen copy of the solo_swing cores before the per-tick speed-up (regression reference).

``kinematics``, ``dynamics``, ``whole_body_ik``, ``adaptive`` and ``controller`` are the
straightforward implementations (per-call validation, per-parameter dynamics basis, numpy
per link) copied verbatim from solo_swing with only the imports changed to this package.
``test_swing_fast_path.py`` checks that the optimised solo_swing modules give the same
results to rounding. Do not edit these files except to fix the reference itself.
"""
