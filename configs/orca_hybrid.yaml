# The default run (basic.yaml) with a0 backed by ORCA: an agent that chooses a0 moves by the
# ORCA velocity toward its next navmesh waypoint, avoiding the other agents and the walls,
# instead of following its path blindly (docs/orca.md, "a0 backed by ORCA"). Everything
# else is basic.yaml's; its policy validates, and is evaluated, in this world. Not trained
# yet: no result of it is reported.
base: basic.yaml
env:
  world:   # merged into basic.yaml's (turn_unit: radians)
    a0_mode: orca   # the world's default: path
