# examples/rllib_ppo.py's default run: RLlib's PPO (new API stack) on the basic scenario with
# the paper's method (frame stack, a0 prior, action masks) and our trainer's PPO settings
# where RLlib has them (configs/basic.yaml). docs/rllib.md says what each section is.
env:                 # SwarmnavMultiAgentEnv's env_config
  # servers: [127.0.0.1:50051, dns:///sim:50051]   # none: each env runner starts its own
  scenario: basic
  agent_count: 80
  world_count: 1
  config:
    turn_unit: radians
  episode_steps: 1000
  seed: 0
model:
  frame_stack: 3
  hidden_units: 256
  layers: 4
  activation: tanh
  a0_prior: 3.0
ppo:                 # keyword arguments of PPOConfig.training()
  gamma: 0.99
  lambda_: 0.95
  clip_param: 0.1
  lr: 2.0e-4
  train_batch_size_per_learner: 16384
  minibatch_size: 4096
  num_epochs: 4
  entropy_coeff: 0.002
  vf_loss_coeff: 0.5
  grad_clip: 0.5
  use_kl_loss: false   # our trainer's PPO has no KL penalty
runners:             # keyword arguments of PPOConfig.env_runners()
  num_env_runners: 2
  num_cpus_per_env_runner: 1
  rollout_fragment_length: auto
fault_tolerance:     # keyword arguments of PPOConfig.fault_tolerance()
  restart_failed_env_runners: true
  delay_between_env_runner_restarts_s: 5.0
run:
  address: null      # a Ray cluster's address (ray.init); null: a local Ray
  iterations: 100
  checkpoint_dir: runs/rllib_basic
