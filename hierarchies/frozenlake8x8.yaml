# Slippery FrozenLake 8x8 (Gymnasium FrozenLake8x8-v1, 200-step time limit), one flat task.
#
# The adapter checks the env's published P against step() and computes the yardstick within the time
# limit: 0.9132 for a policy that knows the steps left, 0.8857 for the best policy of the square alone
# (the infinite-horizon optimal one, cut at 200 steps). `hrlkit run` prints which one it holds a run to.
# With `--set simulator.params.time_feature=true` the state gains steps_left and the yardstick is 0.9132.
# Evaluations are exact on the env's model (no rollouts). MAXQ-Q reaches the yardstick in about 105,000
# steps (seed 0); mb_maxq (--set defaults.learner=mb_maxq) in 140,035. frozenlake8x8_timed.yaml learns
# the policy that knows the time left and reaches 0.9132.
format_version: 1
name: frozenlake8x8
description: Slippery FrozenLake 8x8 within its 200-step limit, flat MAXQ-Q.

simulator:
  name: gymnasium
  params:
    env_id: FrozenLake8x8-v1
    make_kwargs: {is_slippery: true}
    action_names: [Left, Down, Right, Up]

defaults:
  learner: maxq_q
  # gamma < 1: undiscounted, standing still ties with walking to the goal (both worth 1 in the long run).
  params: {alpha: 0.1, gamma: 0.99, exploration: epsilon, epsilon: 0.2}

training:
  steps: 200000
  seed: 0
  eval_every_steps: 5000
  stop_at_optimal: true
  optimal_tolerance: 1e-6

tasks:
  Root:
    doc: The episode ends in a hole or at the goal (reward 1); the abstraction is the whole state.
    children: [Left, Down, Right, Up]
    termination: "false"
    abstraction: [obs]
  # The reward (1 on reaching the goal) depends on where the move starts: a primitive's abstraction
  # must keep the square, or every move is worth the same average reward everywhere.
  Left: {action: Left, abstraction: [obs]}
  Down: {action: Down, abstraction: [obs]}
  Right: {action: Right, abstraction: [obs]}
  Up: {action: Up, abstraction: [obs]}
