# Paper §4.3 "Circle Transport Scenario": 20 agents on a circle of radius 80.
name: circle_transport
description: >-
  Agents stand evenly spaced on a circle of radius 80 about the centre; each goes
  to its antipodal point, so all paths meet in the middle.
arena:
  size: 200
agents: 20
spawn:
  kind: circle
  radius: 80
