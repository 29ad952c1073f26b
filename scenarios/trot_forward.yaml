# Trot in place, then forward at 0.25 and 0.5 m/s.
duration: 6.0
gait: trot
commands:
  - {t: 0.0, vx: 0.0}
  - {t: 1.0, vx: 0.25}
  - {t: 3.5, vx: 0.5}
