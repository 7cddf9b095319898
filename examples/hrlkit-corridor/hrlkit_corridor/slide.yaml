# Push a puck to stop on a mark: the example plugin's slide world, its push behaviour and pd policy,
# trained by hrlkit's built-in active policy search (which evaluates batches through Slide.run_batch).
format_version: 1
name: slide
simulator: {name: slide, params: {marks: 4}}
training: {seed: 0}
tasks:
  Root:
    behaviour: {name: push, params: {policy: pd}}
    children: [Push]
    termination: "false"          # the simulator ends an episode when the puck stops on the mark
    learner: {name: active_policy_search, params: {max_evals: 12, n_init: 6}}
  Push: {action: Push}
