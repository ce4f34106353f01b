# Not a paper scenario: held out for validation during training (configs/basic.yaml's
# `validation` section). Two dense groups swap sides across open ground: a policy that
# waits whenever agents crowd it deadlocks here, which the basic scenario never shows.
name: group_swap
description: >-
  Two groups of agents, packed in 20 x 20 squares at the middle of the left and right
  edges, swap sides across open ground; the groups meet head-on in the middle.
arena:
  size: 200
agents: 30
spawn:
  kind: groups
  groups:                       # no counts: the agents are split evenly (15 + 15)
    - region: [-100, -10, -80, 10]
      goal_region: [80, -10, 100, 10]
    - region: [80, -10, 100, 10]
      goal_region: [-100, -10, -80, 10]
