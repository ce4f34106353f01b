# One policy for every map with a0 backed by ORCA: general.yaml (the mixture of the open
# arena and procedural maps, no safety masks) in a world whose a0 moves an agent by the ORCA
# velocity toward its next navmesh waypoint, avoiding the other agents and the walls
# (docs/orca.md, "a0 backed by ORCA"); the other five actions are the paper's. The a0 prior
# starts the policy near "always a0", that is near ORCA alone; PPO learns when to leave it.
# Its policy validates, and is evaluated, in this world, at general.yaml's temperature 0.3.
base: general.yaml
env:
  world:   # merged into basic.yaml's (turn_unit: radians)
    a0_mode: orca   # the world's default: path
run:
  total_steps: 3000000   # validation levels off within the first million steps (docs/experiments.md)
