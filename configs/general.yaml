# DRAFT, not trained yet: the default run (basic.yaml) on a mixture of maps, to learn a policy
# that is not tied to one. At every reset each session draws a scenario of env.mixture by
# weight and its N from the entry's range; its W worlds share them. Sessions are reset every
# reset_every updates (here about 500 steps of each agent), so every session sees several
# maps over a run. random_obstacle stands in for the procedural scenario (a new map at each
# world reset), which is to replace it once scenarios/procedural.yaml is in.
base: basic.yaml
env:
  mixture:
    basic: {weight: 1.0, agents: [40, 80]}
    pillars: {weight: 1.0, agents: [40, 80]}
    random_obstacle: {weight: 2.0, agents: [40, 80]}   # to become procedural
  reset_every: 5
validation:   # basic.yaml's three maps, and one with obstacles drawn at each reset
  scenarios: {random_obstacle: 80}
