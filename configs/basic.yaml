# The default run (`make train`): the paper's setup (Table 1, as in paper_table1.yaml) on the
# basic scenario with N = 80 and 4 x 256 fully connected layers, with bigger rollouts and a
# longer, gentler schedule: 16,384 agent-steps per update (about 100 steps of each of the
# 160 agents) in minibatches of 4,096, 4 epochs, 14 M agent-steps at a learning rate of
# 2e-4 decaying to 0; a larger entropy bonus, turns of 1 radian per step, and validation on
# three maps to pick best.pt. Why it departs from Table 1 where it does: docs/experiments.md.
env:
  scenario: basic
  agents: 80
  worlds: 1
  sessions: 2
  world:
    turn_unit: radians   # a3 / a4 turn 1 radian per step (Unity's physics unit); the world's default: degrees
model:
  hidden_units: 256
  layers: 4
  frame_stack: 3   # not in the paper: the last 3 observations, so motion is visible
  a0_prior: 3.0    # not in the paper: start near the navigate policy
ppo:
  gamma: 0.99
  gae_lambda: 0.95
  clip: 0.1
  learning_rate: 2.0e-4   # Table 1: 3e-4
  anneal_lr: true
  buffer_size: 16384   # Table 1: 2048
  batch_size: 4096     # Table 1: 2048
  epochs: 4            # the paper is silent; ML-Agents' default is 3
  entropy_coef: 0.002   # Table 1: 0.0005
run:
  method: hybrid
  total_steps: 14000000   # Table 1: 5 M
  checkpoint_every: 50
validation:   # not in the paper: best.pt is the checkpoint that does best greedily on held-out maps
  every: 50   # updates, as run.checkpoint_every
  scenarios: {basic: 80, group_swap: 30, pillars: 80}   # N of each
  trials: 2000
  max_steps: 5000
