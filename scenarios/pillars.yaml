# Not a paper scenario: held out for validation during training (configs/basic.yaml's
# `validation` section). A grid of pillars over the whole arena: a policy that leaves a0
# beside an obstacle and runs into it shows here, which the basic scenario never asks.
name: pillars
description: >-
  A 4 x 4 grid of 12 x 12 square pillars, 50 apart, over open ground; starts and goals
  are uniform over the free space, as in basic.
arena:
  size: 200
agents: 80
obstacles:
  - rect: [-81, -81, -69, -69]
  - rect: [-81, -31, -69, -19]
  - rect: [-81, 19, -69, 31]
  - rect: [-81, 69, -69, 81]
  - rect: [-31, -81, -19, -69]
  - rect: [-31, -31, -19, -19]
  - rect: [-31, 19, -19, 31]
  - rect: [-31, 69, -19, 81]
  - rect: [19, -81, 31, -69]
  - rect: [19, -31, 31, -19]
  - rect: [19, 19, 31, 31]
  - rect: [19, 69, 31, 81]
  - rect: [69, -81, 81, -69]
  - rect: [69, -31, 81, -19]
  - rect: [69, 19, 81, 31]
  - rect: [69, 69, 81, 81]
spawn:
  kind: uniform
