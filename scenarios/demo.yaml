# The demo: stand, trot forward, turn, walk sideways, a walk <-> trot duty-factor change, a push.
duration: 14.0
gait: trot
commands:
  - {t: 0.0, vx: 0.0, vy: 0.0, wz: 0.0}
  - {t: 1.0, vx: 0.3}
  - {t: 4.0, vx: 0.3, wz: 0.6}
  - {t: 6.0, vx: 0.0, vy: 0.2, wz: 0.0}
  - {t: 8.0, vx: 0.25, vy: 0.0}
  - {t: 13.0, vx: 0.0}
gait_changes:
  - {t: 8.5, duty_factor: 0.65}
  - {t: 10.5, duty_factor: 0.5}
pushes:
  - {t: 12.0, force: [0.0, 15.0, 0.0], duration: 0.1}
