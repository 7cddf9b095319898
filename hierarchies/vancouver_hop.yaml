# The thesis's Vancouver taxi (§2.3, Fig. 2.3 right) on the city map in hop mode: the Follow and
# Drive layers are replaced by one Hop primitive that moves the taxi to an adjacent intersection
# and is charged the driving time (Table 2.1's discrete problem).
#   Root -> Get, Put
#   Get  -> Pickup, Park, Navigate(T = node of PassLoc)     (+750 pseudo-reward on pickup)
#   Put  -> Dropoff, Park, Navigate(T = node of PassDest)   (+750 pseudo-reward on delivery)
#   Navigate(T) -> Hop(WP) for each intersection WP adjacent to TaxiLoc   (V_Nav, Algorithm 3)
# Navigate learns with V_Nav as in vancouver.yaml (kernel widths in the map's median street lengths,
# so the file works on any city); the tasks above it with MAXQ-Q. For tabular MAXQ-Q everywhere:
# --set tasks.Navigate.learner=maxq_q (it needs ~200,000 steps on this map, not 400 episodes).
format_version: 1
name: vancouver_hop
description: The Vancouver taxi on its 61-intersection map, one intersection per step.

simulator:
  name: city_hop
  params: {map_file: maps/vancouver.yaml}

defaults:
  learner: maxq_q
  params: {alpha: 0.4, gamma: 0.999, epsilon: 0.1}    # §4.3

training:
  episodes: 400
  seed: 0
  eval_every_steps: 5000
  eval_episodes: 100

tasks:
  Root:
    doc: No learning needed; the subtasks' terminations decide (T_Root = PassLoc = PassDest).
    children: [Get, Put]
    termination: PassLoc == PassDest
    abstraction: []
  Get:
    children:
      - Pickup
      - Park
      - {task: Navigate, bind: {T: stand_node(PassLoc)}, abstraction: []}
    termination: PassLoc == 0 or PassLoc == PassDest
    abstraction: [LegalLoad, Stopped]
    rewards: [{when: PassLoc == 0, value: 750}]
  Put:
    children:
      - Dropoff
      - Park
      - {task: Navigate, bind: {T: stand_node(PassDest)}, abstraction: []}
    termination: PassLoc > 0 or PassLoc == PassDest
    abstraction: [LegalLoad, Stopped]
    rewards: [{when: PassLoc == PassDest, value: 750}]
  Navigate:
    params: [T]
    children:
      - {task: Hop, bind: {WP: {domain: adjacent_nodes}}}
    termination: TaxiLoc == T
    abstraction: [TaxiLoc, T]
    learner:
      name: vnav
      params: {exploration: ei, ei_epsilon: 0.2, ei_epsilon_end: 0.02, lengthscale_streets: 1,
               lengthscale_end_streets: 0.5, anneal_episodes: 200}
  Hop:
    params: [WP]
    action: Hop
    args: [WP]
    abstraction: [TaxiLoc, WP]
  Park:
    doc: Hard-coded (§2.3) - brake until the taxi stands still; not executable once stopped.
    children: [Brake]
    behaviour: {name: constant_action}
    termination: Stopped
    abstraction: [Stopped]
  Brake: {action: Park, abstraction: [Stopped]}
  Pickup: {action: Pickup, abstraction: [LegalLoad, Stopped]}
  Dropoff: {action: Dropoff, abstraction: [LegalLoad, Stopped]}
