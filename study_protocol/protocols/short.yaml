# The paper's conditions with trials of a few seconds, for demos and tests.
name: short
description: >-
  Same conditions and order as the default protocol; one 4 s training trial
  and one 6 s test trial per condition.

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
  - {kind: training, duration_s: 4}
  - {kind: test, duration_s: 6}

questionnaires: [nasa_tlx, likert]
outcomes: [grab, pour, dispose]
