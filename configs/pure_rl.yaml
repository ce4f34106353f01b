# The paper's "Pure RL" baseline (§4.2): the default run (basic.yaml) with a0 masked out,
# over 8 M agent-steps: the same trainer, network, rollouts, learning rate, entropy bonus,
# validation and radian turns.
# The observation is the default preset, whose path_direction points at the next waypoint
# of the path planned at the trial's start (on basic: straight at the goal); without a0 the
# path is never replanned. With Table 1's rollouts and the world's 1-degree turns, this
# baseline learned to stand still (README, Results).
env:
  scenario: basic
  agents: 80
  worlds: 1
  sessions: 2
  world:
    turn_unit: radians   # the world's default: degrees
model:
  hidden_units: 256
  layers: 4
  frame_stack: 3
  a0_prior: 3.0    # no effect: a0 is masked
ppo:
  gamma: 0.99
  gae_lambda: 0.95
  clip: 0.1
  learning_rate: 2.0e-4   # Table 1: 3e-4
  anneal_lr: true
  buffer_size: 16384   # Table 1: 2048
  batch_size: 4096     # Table 1: 2048
  epochs: 4
  entropy_coef: 0.002   # as basic.yaml
run:
  method: pure_rl
  total_steps: 8000000   # Table 1: 5 M
  checkpoint_every: 50
validation:   # as basic.yaml: best.pt is the checkpoint that does best greedily on held-out maps
  every: 50
  scenarios: {basic: 80, group_swap: 30, pillars: 80}
  trials: 2000
  max_steps: 5000
