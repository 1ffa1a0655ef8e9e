# Section 5.1: teleoperation mapping in omnidirectional translation, no obstacles. Positive and
# negative longitudinal commands, then a lateral acceleration (15-18 s) and reversal (19-22 s)
# (Fig. 4); the delayed mapped command must follow the intent.
name: mapping
duration: 30.0
seed: 2
operator:
  type: script
  commands:
    - {t: 0.0, v: [0.5, 0.0]}
    - {t: 5.0, v: [0.3, 0.0]}
    - {t: 8.0, v: [-0.3, 0.0]}
    - {t: 11.0, v: [0.0, 0.0]}
    - {t: 15.0, v: [0.0, 0.25]}
    - {t: 19.0, v: [0.0, -0.25]}
    - {t: 22.0, v: [0.0, 0.0]}
