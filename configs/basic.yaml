# The default run (`make train`): the paper's setup (Table 1, as in paper_table1.yaml) on the
# basic scenario with N = 80 and 4 x 256 fully connected layers, with bigger rollouts and a
# longer, gentler schedule: 16,384 agent-steps per update (about 100 steps of each of the
# 160 agents) in minibatches of 4,096, 4 epochs, 14 M agent-steps at a learning rate of
# 2e-4 decaying to 0. With Table 1's 2,048 (13 steps per agent) the policy learned slower
# and to a lower success and a higher EDP; with 3e-4 over 10 M, the best checkpoint scored
# below this run's last one at N = 40, 80 and 120 (README, Results).
# Turns are 1 radian per step (Unity's physics unit for angular velocity), not the world's
# default 1 degree: at 1 degree a3 / a4 barely change the heading, so an agent can only
# wait or back up along its path; at 1 radian it can step aside. Trained the same way, the
# degree policy scored 0.967 / 0.936 at N = 80 / 120 on basic, this one 0.983 / 0.971
# (README, Results: 20,000 trials a row; run seed 0 at entropy bonus 0.0005, where seed 1
# ended at 0.951 / 0.912, locking where agents start packed; at 0.002 no seed of three did).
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
  entropy_coef: 0.002   # 0.0005 left run seed 1 locked where agents start packed (README, Results)
run:
  method: hybrid
  total_steps: 14000000   # Table 1: 5 M
  checkpoint_every: 50
validation:   # not in the paper: best.pt is the checkpoint that does best greedily on held-out maps
  every: 50   # updates, as run.checkpoint_every
  scenarios: {basic: 80, group_swap: 30, pillars: 80}   # N of each
  trials: 2000
  max_steps: 5000
