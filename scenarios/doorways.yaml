# Not a paper scenario: a held-out map for validation during training, in no shipped
# config (add it with `--validation.scenarios`; README, "Validation and best.pt"). Two
# crossing walls with four doorways each, 6 wide (an agent is 2 across): the cross-road
# streams meet head-on in them, where the contact mask stops both sides. A policy that
# keeps pressing forward can lock a doorway; backing off or stepping aside clears it.
# At temperature 0.5 with both masks, N = 80, 5,000 steps: the update-50 checkpoint of
# the masked run with seed 1, which times out in 8 % of random_obstacle's trials at
# N = 80, ended 820 of 2,000 trials here; the same run's update-638 checkpoint ended all.
name: doorways
description: >-
  Cross-road starts and goals on either side of two crossing walls, each with four
  doorways 6 wide; the streams meet head-on in the doorways.
arena:
  size: 200
agents: 80
obstacles:
  - rect: [-2, -88, 2, -63]
  - rect: [-2, -57, 2, -23]
  - rect: [-2, -17, 2, 17]
  - rect: [-2, 23, 2, 57]
  - rect: [-2, 63, 2, 88]
  - rect: [-88, -2, -63, 2]
  - rect: [-57, -2, -23, 2]
  - rect: [-17, -2, -2, 2]
  - rect: [2, -2, 17, 2]
  - rect: [23, -2, 57, 2]
  - rect: [63, -2, 88, 2]
spawn:
  kind: opposite_edges
  depth: 5
