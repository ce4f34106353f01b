# Paper §4.3 "Cross Road Scenario": start on a random edge, goal on the opposite edge.
name: cross_road
description: >-
  The basic square; each agent starts near a random one of the four edges and goes
  to a random point near the opposite edge, so the four streams cross in the middle.
arena:
  size: 200
agents: 80
spawn:
  kind: opposite_edges
  depth: 5          # starts and goals lie within 5 of their edge
