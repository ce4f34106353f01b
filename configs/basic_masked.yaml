# The default run (basic.yaml) trained in a world with both safety masks on and a crowding
# penalty, cut to a 30-minute budget: 3 epochs over 10.5 M agent-steps instead
# of 4 over 14 M. None of the three is in the paper. Its policy is meant to be evaluated
# with both masks on (its world config has them), and it validates as basic.yaml does, in
# this masked world. What each seed did with it: docs/experiments.md.
base: basic.yaml
env:
  world:   # merged into basic.yaml's (turn_unit: radians)
    mask_blocked_moves: true   # a2 / a5 masked where they would hit a static obstacle
    mask_contact_moves: true   # a0 / a2 / a5 masked where they could end in contact with another agent
    rewards:
      crowding: -0.05   # in every step an agent ends within d_safe + 2 v0 of another; the world's default: 0
ppo:
  epochs: 3   # basic.yaml: 4
run:
  total_steps: 10500000   # basic.yaml: 14 M
