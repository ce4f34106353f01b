# Not a paper scenario: a training map that changes at every reset. Each world draws a
# new map from its RNG: a grid of cells, each rooms with doors, corridors with
# bottlenecks, walls of random length and angle, a pillar field, or open ground
# (scenarios/README.md, "Procedural maps").
name: procedural
description: >-
  A new map at every reset: cells of rooms, corridors, walls, pillars and open ground
  in equal shares, obstacle density drawn in [0.3, 0.8]; starts and goals uniform over
  the free space, as in basic.
arena:
  size: 120
agents: 40
procedural:
  kinds: {rooms: 1, corridors: 1, walls: 1, pillars: 1, open: 1}
  density: [0.3, 0.8]
  cell_size: [30, 50]
  door_width: [5, 8]
  corridor_width: [8, 14]
  pillar_size: [2, 8]
spawn:
  kind: uniform
