# Paper §4.3 "Four-Wall Scenario" (Fig. "The Four-Wall(FW) Scenario"), N = 30.
name: four_wall
description: >-
  Two groups cross between opposite corner squares: one starts in [80, 100]^2 and
  goes to [-100, -80]^2, the other does the opposite. Four walls, the sides of a
  100 x 100 square around the centre with gaps at its corners, stand in the way:
  the straight route passes through the gaps, and both groups meet there.
arena:
  size: 200
agents: 30
obstacles:
  - rect: [-35, 48, 35, 52]     # top wall
  - rect: [-35, -52, 35, -48]   # bottom wall
  - rect: [-52, -35, -48, 35]   # left wall
  - rect: [48, -35, 52, 35]     # right wall
spawn:
  kind: groups
  groups:                       # no counts: the agents are split evenly (15 + 15)
    - region: [80, 80, 100, 100]
      goal_region: [-100, -100, -80, -80]
    - region: [-100, -100, -80, -80]
      goal_region: [80, 80, 100, 100]
