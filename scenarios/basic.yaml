# Paper §4.1 / §4.3 "Basic Scenario": the training scenario.
name: basic
description: >-
  A 200 x 200 square, no obstacles but its border; every agent starts at a random
  point and goes to a random point of the square.
arena:
  size: 200
agents: 80
spawn:
  kind: uniform
