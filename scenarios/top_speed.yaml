# Top speed (the walking issue's moonshot): 1.0 m/s, then 1.5 m/s forward.
duration: 12.0
gait: trot
commands:
  - {t: 0.0, vx: 0.0}
  - {t: 1.0, vx: 1.0}
  - {t: 4.0, vx: 1.5}
