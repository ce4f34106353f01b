# The paper's "Pure RL" baseline (§4.2): the same trainer and network with a0 masked out.
env:
  scenario: basic
  agents: 80
run:
  method: pure_rl
  total_steps: 5000000
