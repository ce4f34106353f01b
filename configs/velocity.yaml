# The velocity action mode on the default run's world (basic, N = 80): each agent sends a
# velocity (vx, vy) in its own frame, clipped by the world to |v| <= v0, instead of one of the
# paper's six actions, and the actor is a diagonal Gaussian over it (state-independent
# log-std, as CleanRL's continuous PPO and ML-Agents). No a0: the policy must learn both to
# reach its goal (observation: goal_direction, path_direction) and to avoid the others.
# One run of at most 45 minutes wall (run.max_minutes); its table: docs/experiments.md.
base: basic.yaml
env:
  world:   # merged into basic.yaml's (turn_unit: radians)
    action_mode: velocity   # the world's default: discrete
model:
  action_head: gaussian   # fits env.world.action_mode (the config refuses a mismatch)
ppo:
  learning_rate: 3.0e-4   # CleanRL's continuous PPO
  entropy_coef: 0.0       # CleanRL's continuous PPO: the log-std is learned, no bonus
run:
  total_steps: 10000000   # what 45 minutes of this trainer reach here, so the rate anneals to 0
  max_minutes: 45
