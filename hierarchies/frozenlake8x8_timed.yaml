# Slippery FrozenLake 8x8 (Gymnasium FrozenLake8x8-v1) with the time left in the state: the 200-step optimum.
#
# Within the env's 200-step limit the best return is 0.91322 for a policy that knows the steps left, against
# 0.88565 for the best policy of the square alone (frozenlake8x8.yaml). time_feature adds steps_left, a clock:
# one less each step, the episode over at 0. mb_maxq then learns what each move does once per square (the
# model leaves the clock out) and plans backwards over the time left, exactly within its model
# (plan_in_time). Undiscounted: with a time limit every return is finite. The primitives' values are the
# mean reward seen (alpha 1, alpha_decay 1), as a model's are. Evaluations are exact on the env's model.
format_version: 1
name: frozenlake8x8_timed
description: Slippery FrozenLake 8x8 with steps_left in the state, model-based MAXQ planning in time.

simulator:
  name: gymnasium
  params:
    env_id: FrozenLake8x8-v1
    make_kwargs: {is_slippery: true}
    action_names: [Left, Down, Right, Up]
    time_feature: true

defaults:
  learner: mb_maxq
  params: {gamma: 1.0, alpha: 1.0, alpha_decay: 1.0, exploration: epsilon, epsilon: 0.2}

training:
  steps: 200000
  seed: 0
  eval_every_steps: 5000
  stop_at_optimal: true
  optimal_tolerance: 4.5e-3  # 0.5 % of the optimum

tasks:
  Root:
    doc: The episode ends in a hole, at the goal (reward 1) or with no steps left.
    children: [Left, Down, Right, Up]
    termination: "false"
    abstraction: [obs, steps_left]
  # A move's reward depends on the square, not on the time left.
  Left: {action: Left, abstraction: [obs]}
  Down: {action: Down, abstraction: [obs]}
  Right: {action: Right, abstraction: [obs]}
  Up: {action: Up, abstraction: [obs]}
