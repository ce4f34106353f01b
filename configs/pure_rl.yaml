# The paper's "Pure RL" baseline (§4.2): the default run (basic.yaml) with a0 masked out,
# over 8 M agent-steps: the same trainer, network, rollouts, learning rate, entropy bonus,
# validation and radian turns.
# The observation is the default preset, whose path_direction points at the next waypoint
# of the path planned at the trial's start (on basic: straight at the goal); without a0 the
# path is never replanned. What it learned in other setups: docs/experiments.md.
base: basic.yaml
run:
  method: pure_rl   # a0 masked out, so model.a0_prior has no effect
  total_steps: 8000000   # basic.yaml: 14 M; Table 1: 5 M
