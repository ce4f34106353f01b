# A short run that shows the whole loop (a small arena, few agents, small networks).
env:
  scenario: basic
  agents: 8
  worlds: 2
  arena_size: 40.0
  world: {max_trial_steps: 200}
model:
  hidden_units: 64
  layers: 2
ppo:
  buffer_size: 1024
  batch_size: 256
  learning_rate: 1.0e-3
run:
  total_steps: 200000
  checkpoint_every: 20
