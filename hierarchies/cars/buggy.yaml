# A low-powered off-road dune buggy with soft suspension (thesis §4.1, Fig. 4.1).
# All-wheel drive, knobbly tyres with less grip and a soft carcass, high centre
# of gravity, lots of body roll and slow steering.
# Units are SI; see hrlkit.plugins.car.presets.SCHEMA for each key.
name: buggy
description: Low-powered all-wheel-drive off-road buggy on knobbly tyres with soft suspension.
chassis:
  mass: 950             # kg, whole car
  yaw_inertia: 1400     # kg m^2
  roll_inertia: 320     # kg m^2, sprung mass about the CG
  pitch_inertia: 1200   # kg m^2, sprung mass about the CG
  wheelbase: 2.45       # m
  cg_to_front: 1.15     # m
  cg_height: 0.58       # m (high: long-travel suspension)
  track: 1.55           # m
  length: 3.90          # m
  width: 1.80           # m
  height: 1.30          # m
engine:
  power: 55000          # W (about 75 hp)
  max_drive_force: 4500   # N
  drive: all
brakes:
  max_force: 7000       # N at throttle -1
  front_share: 0.55
tyres:
  radius: 0.36          # m
  wheel_mass: 22        # kg per corner
  friction: 0.85        # peak mu (knobbly tyres on tarmac)
  cornering_stiffness: 8    # 1/rad per N of load (soft carcass)
  load_sensitivity: 0.15
  rolling_resistance: 0.025
suspension:
  stiffness: 14000      # N/m per wheel (soft)
  damping: 1500         # N s/m per wheel
  anti_roll_front: 2000   # N/m
  anti_roll_rear: 0       # N/m
  travel: 0.15          # m either side of static
aero:
  drag_area: 1.10       # m^2 (Cd A)
steering:
  max_angle_deg: 32     # road-wheel angle at steer = 1
  rate_deg_s: 60        # slow: road wheels lock to lock in about 1 s
