# The paper's "Pure RL" baseline (§4.2): the same trainer and network with a0 masked out.
# Entropy bonus at ML-Agents' default (0.005): with the hybrid's 0.0005 it settles on
# standing still (measured: no trial ended after 3.5 M agent-steps).
env:
  scenario: basic
  agents: 80
ppo:
  entropy_coef: 0.005
run:
  method: pure_rl
  total_steps: 5000000
