"""Stance control of Solo-12: convex MPC of the ground forces and their joint torques.

Pure core (no ROS): ``convex_mpc`` (Di Carlo 2018 convex MPC on OSQP), ``reference``
(reference trajectory and foot prediction), ``stance`` (forces → stance-leg torques with
pinocchio), ``controller`` (the facade the stance node uses), ``bench`` (timing).
"""
