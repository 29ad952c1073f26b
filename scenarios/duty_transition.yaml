# The paper's continuous gait: trot (beta 0.5) -> walk (beta 0.75) -> trot while moving.
duration: 12.0
gait: trot
commands:
  - {t: 0.0, vx: 0.0}
  - {t: 0.5, vx: 0.2}
gait_changes:
  - {t: 4.0, duty_factor: 0.75}
  - {t: 8.0, duty_factor: 0.5}
