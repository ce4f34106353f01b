# One policy for every map: the default run (basic.yaml) trained on a mixture of the open
# arena and procedural maps (a new map of rooms, corridors, walls, pillars or open ground
# at every world reset, scenarios/procedural.yaml), without safety masks. At every reset
# each session draws a scenario of env.mixture by weight and its N from the entry's range;
# its W worlds share them, and each world draws its own procedural map. Sessions are reset
# every reset_every updates, so a run sees several hundred maps. Validation picks best.pt on
# maps it never trains on (group_swap, pillars) and on procedural maps of the validator's
# own seed. The paper's test maps (cross_road, four_wall, random_obstacle,
# circle_transport) and doorways are in no mixture and no validation set.
# The policy acts at temperature 0.3 in validation and in every table (swarmnav-tables
# --temperature 0.3): acting greedily, agents that meet at a door or a wall can lock until
# they time out (docs/experiments.md).
base: basic.yaml
env:
  worlds: 2
  mixture:
    basic: {weight: 1.0, agents: [40, 120]}        # arena 200
    procedural: {weight: 2.0, agents: [20, 60]}    # arena 120: 40 agents here crowd like 110 on basic
  reset_every: 5
run:
  total_steps: 10000000
  max_minutes: 45   # the budget of one run on a 2-core machine
validation:
  scenarios: {basic: 80, group_swap: 30, pillars: 80, procedural: 40}
  trials: 1500
  temperature: 0.3
