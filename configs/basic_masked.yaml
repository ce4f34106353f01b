# The default run (basic.yaml) trained in a world with both safety masks on and a crowding
# penalty, cut to fit 30 minutes on a 2-core CPU: mask_blocked_moves (a2 / a5 masked where
# they would hit a static obstacle) and mask_contact_moves (a0 / a2 / a5 masked where they
# could end in contact with another agent), so no trial of training ends in a collision;
# rewards.crowding -0.05 in every step an agent ends within d_safe + 2 v0 of another, so
# that pressing into a crowd still costs something; 3 epochs over 10.5 M agent-steps
# instead of 4 over 14 M. None of the three is in the paper. Its policy is meant to be
# evaluated with both masks on (its world config has them). Without the crowding term the
# same run's agents jammed among random obstacles, and at -0.01 they still did at N = 120;
# at -0.05 run seed 0 meets every table; seed 1's best.pt still jams there, and seed 2
# misses cross_road's EDP at N = 200 (README, Results).
env:
  scenario: basic
  agents: 80
  worlds: 1
  sessions: 2
  world:
    turn_unit: radians   # the world's default: degrees
    mask_blocked_moves: true
    mask_contact_moves: true
    rewards:
      crowding: -0.05   # the world's default: 0
model:
  hidden_units: 256
  layers: 4
  frame_stack: 3
  a0_prior: 3.0
ppo:
  gamma: 0.99
  gae_lambda: 0.95
  clip: 0.1
  learning_rate: 2.0e-4   # Table 1: 3e-4
  anneal_lr: true
  buffer_size: 16384   # Table 1: 2048
  batch_size: 4096     # Table 1: 2048
  epochs: 3            # basic.yaml: 4
  entropy_coef: 0.002
run:
  method: hybrid
  total_steps: 10500000   # basic.yaml: 14 M
  checkpoint_every: 50
validation:   # as basic.yaml, in this config's masked world
  every: 50
  scenarios: {basic: 80, group_swap: 30, pillars: 80}
  trials: 2000
  max_steps: 5000
