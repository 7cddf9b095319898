# A high-powered race car with stiff suspension (thesis §4.1, Fig. 4.1).
# Rear-wheel drive, slick tyres, low centre of gravity, quick steering.
# Units are SI; see hrlkit.plugins.car.presets.SCHEMA for each key.
name: race
description: High-powered rear-drive race car on slick tyres with stiff suspension.
chassis:
  mass: 1150            # kg, whole car
  yaw_inertia: 1700     # kg m^2
  roll_inertia: 350     # kg m^2, sprung mass about the CG
  pitch_inertia: 1500   # kg m^2, sprung mass about the CG
  wheelbase: 2.60       # m
  cg_to_front: 1.20     # m (46% of the weight on the front axle)
  cg_height: 0.38       # m
  track: 1.62           # m
  length: 4.40          # m
  width: 1.90           # m
  height: 0.90          # m
engine:
  power: 290000         # W (about 390 hp)
  max_drive_force: 11000  # N
  drive: rear
brakes:
  max_force: 16000      # N at throttle -1 (1.4 g demanded; ABS holds each tyre at 0.9 of its grip)
  front_share: 0.62
tyres:
  radius: 0.32          # m
  wheel_mass: 20        # kg per corner
  friction: 1.25        # peak mu (slicks)
  cornering_stiffness: 17   # 1/rad per N of load
  load_sensitivity: 0.10
  rolling_resistance: 0.012
suspension:
  stiffness: 90000      # N/m per wheel (stiff)
  damping: 7000         # N s/m per wheel
  anti_roll_front: 35000  # N/m
  anti_roll_rear: 20000   # N/m
  travel: 0.06          # m either side of static
aero:
  drag_area: 0.72       # m^2 (Cd A)
steering:
  max_angle_deg: 28     # road-wheel angle at steer = 1
  rate_deg_s: 300       # road wheels lock to lock in about 0.2 s
