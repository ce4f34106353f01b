# The paper's training setup (Table 1) exactly: the hybrid policy (a0 + five moves) on the
# basic scenario with N = 80, 4 fully connected layers of 256 units (= TrainConfig's defaults).
env:
  scenario: basic
  agents: 80
  worlds: 1
  sessions: 2
model:
  hidden_units: 256
  layers: 4
  frame_stack: 3   # not in the paper: the last 3 observations, so motion is visible
  a0_prior: 3.0    # not in the paper: start near the navigate policy
ppo:
  gamma: 0.99
  gae_lambda: 0.95
  clip: 0.1
  learning_rate: 3.0e-4
  anneal_lr: true
  buffer_size: 2048
  batch_size: 2048
  epochs: 3
  entropy_coef: 0.0005
run:
  method: hybrid
  total_steps: 5000000
  checkpoint_every: 50
