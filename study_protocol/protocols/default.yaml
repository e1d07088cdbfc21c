# The user study of "Local Linearity is All You Need (in Data-Driven
# Teleoperation)", Section IV-B: mode switching first, then NOAH, AE (Loss) and
# SCL in counterbalanced order, single-blind. Each condition: two training
# trials of 2 min, then two test trials of 3 min, then NASA-TLX and the
# 7-point Likert survey.
name: default
description: >-
  The paper's study: mode switching first, then three action maps in a
  counterbalanced order; 2 x 120 s training and 2 x 180 s test trials each.

conditions:
  - id: ms
    kind: mode_switching
    speed_gain: 1.0
    label: Method A
  - id: noah
    kind: action_map
    map: maps/noah
    speed_gain: 1.0
    label: Method B
  - id: ae_loss
    kind: action_map
    map: maps/ae_loss
    speed_gain: 1.0
    label: Method C
  - id: scl
    kind: action_map
    map: maps/scl
    speed_gain: 1.0
    label: Method D

first: ms
counterbalanced: [noah, ae_loss, scl]
counterbalancing: latin_square
seed: 0

trials:
  - {kind: training, duration_s: 120}
  - {kind: training, duration_s: 120}
  - {kind: test, duration_s: 180}
  - {kind: test, duration_s: 180}

questionnaires: [nasa_tlx, likert]
outcomes: [grab, pour, dispose]
