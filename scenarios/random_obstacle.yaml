# Paper §4.3 "Random Obstacle Scenario": random rectangles, starts and goals as in
# cross road; the paper runs N = 80 and N = 120.
name: random_obstacle
description: >-
  The cross-road rule in a square holding 15 axis-aligned rectangles of random
  sides between 8 and 30, drawn anew at each reset. The edge bands where agents
  start and arrive are kept clear of rectangles.
arena:
  size: 200
agents: 80
random_obstacles:
  count: 15
  size: [8, 30]
  keep_clear:                   # the four edge bands of the spawn rule
    - [-100, -100, 100, -95]
    - [95, -100, 100, 100]
    - [-100, 95, 100, 100]
    - [-100, -100, -95, 100]
spawn:
  kind: opposite_edges
  depth: 5
