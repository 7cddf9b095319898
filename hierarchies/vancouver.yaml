# The thesis's Vancouver taxi with continuous vehicle dynamics (§2.3, Fig. 2.3 right):
#   Root -> Get, Put
#   Get  -> Pickup, Park, Navigate(T = node of PassLoc)     (+750 pseudo-reward on pickup)
#   Put  -> Dropoff, Park, Navigate(T = node of PassDest)   (+750 pseudo-reward on delivery)
#   Navigate(T) -> Follow(WP) for each intersection WP adjacent to TaxiLoc   (V_Nav, Algorithm 3)
#   Follow(WP)  -> Drive(steer, throttle): the trained 15-weight tracking controller (Fig. 3.1)
#   Park        -> Drive(0, -1): hard-coded brakes until the car stands still
# Navigate learns with V_Nav (a GP over map coordinates, EI exploration); the tasks above it with
# MAXQ-Q. Switch a task's learner with e.g. --set tasks.Navigate.learner=maxq_q, or every
# composite task's with --set defaults.learner=mb_maxq (Navigate keeps its own unless overridden).
# The car is the numpy model; `vehicle: pybullet` drives the pybullet car (live physics, slow).
format_version: 1
name: vancouver
description: The Vancouver taxi that drives - continuous car, trained Follow, V_Nav path learning, MAXQ above.

simulator:
  name: city_drive
  params:
    map_file: maps/vancouver.yaml
    car: race
    vehicle: numpy
    follow_weights: weights/follow_race.json   # trained by hierarchies/follow_race.yaml (active policy search)
    # atlas: every street is driven once at start-up and replayed (intersection states snapped to canonical
    # ones; an exact optimum); live integrates the physics at every step (~10x slower, no exact optimum).
    driving: atlas

defaults:
  learner: maxq_q
  params: {alpha: 0.4, gamma: 0.999, epsilon: 0.1}    # §4.3

training:
  episodes: 400
  seed: 0
  eval_every_steps: 50000
  eval_episodes: 100
  checkpoint_every_episodes: 100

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
    doc: Active path learning (Algorithm 3) - chooses the next intersection WP until TaxiLoc = T.
    params: [T]
    children:
      - {task: Follow, bind: {WP: {domain: adjacent_nodes}}}
    termination: TaxiLoc == T
    abstraction: [TaxiLoc, T]
    learner:
      name: vnav
      # Kernel widths in the map's median street lengths (145 m here): the same file works on any city.
      params: {exploration: ei, ei_epsilon: 0.2, ei_epsilon_end: 0.02, lengthscale_streets: 1,
               lengthscale_end_streets: 0.5, anneal_episodes: 200}
  Follow:
    doc: The trained tracking controller drives the street LastLoc -> WP (T_Follow = TaxiLoc = WP).
    params: [WP]
    children: [Drive]
    behaviour: {name: follow_edge}
    termination: TaxiLoc == WP
    abstraction: [TaxiLoc, WP, Stopped]     # V(Follow(WP), s) as Navigate sees it: the cost of this street
    learner: {name: return_value, params: {gamma: 0.999}}
  Park:
    doc: Hard-coded (§2.3) - steer 0, throttle -1 until the car stands still; not executable once stopped.
    children: [Drive]
    behaviour: {name: constant_action, params: {args: [0, -1]}}
    termination: Stopped
    abstraction: [Stopped]
    learner: {name: return_value, params: {gamma: 0.999}}
  Drive: {action: Drive, abstraction: []}
  Pickup: {action: Pickup, abstraction: [LegalLoad, Stopped]}
  Dropoff: {action: Dropoff, abstraction: [LegalLoad, Stopped]}
