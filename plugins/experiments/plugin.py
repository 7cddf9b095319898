"""The experiments' hooks: the thesis's figures and tables, and the optimiser's benchmark, one module each."""
from __future__ import annotations

import hrlkit

from . import bo_functions, follow, policy_size, taxi, vancouver, vancouver_hop, vnav_map


@hrlkit.hookimpl
def register_experiments():
    C, P = hrlkit.Component, hrlkit.Param
    return [
        C("experiment", "taxi", taxi.run,
          [P("seeds", "int", 10, "seeds per method"),
           P("quick", "bool", False, "small budgets (smoke test)"),
           P("methods", "str", "", "comma-separated subset of the methods (default: all)")],
          doc="flat Q, MAXQ-Q, MB-MAXQ, RAR on the 5x5 Taxi (also rainy) and Taxi-v4: steps to the optimal policy"),
        C("experiment", "vancouver-hop", vancouver_hop.run,
          [P("seeds", "int", 10, "seeds per method"),
           P("quick", "bool", False, "small budgets (smoke test)"),
           P("methods", "str", "flat Q,MAXQ-Q,RAR,MB-MAXQ", "comma-separated subset of the methods")],
          doc="flat Q, MAXQ-Q, RAR, MB-MAXQ on the Vancouver map: return vs simulated hours"),
        C("experiment", "vnav-map", vnav_map.run, [P("quick", "bool", False, "a coarser heat map")],
          doc="the GP estimate of V_Nav after one route, small vs large kernel width (thesis Fig. 4.5/4.6)"),
        C("experiment", "vancouver", vancouver.run,
          [P("seeds", "int", 10, "seeds per method"),
           P("quick", "bool", False, "one hour of driving per run (smoke test)"),
           P("sim", "str", "drive", "drive: the continuous taxi (vancouver.yaml); hop: the hop-mode taxi "
             "(vancouver_hop.yaml, 300 h per run)", choices=("drive", "hop"))],
          doc="V_Nav GP vs ε-greedy vs MB-MAXQ vs MAXQ-Q vs RAR on the continuous Vancouver taxi: return vs "
              "driving hours and vs computation (thesis Fig. 4.3/4.4)"),
        C("experiment", "policy-size", policy_size.run, [P("quick", "bool", False, "small budgets")],
          doc="size of the stored policy, flat vs hierarchical (thesis Table 2.1)"),
        C("experiment", "bo-functions", bo_functions.run,
          [P("seeds", "int", 10, "seeds per method"),
           P("quick", "bool", False, "two small functions, few seeds")],
          doc="our GP/EI/DIRECT optimiser vs random search, CMA-ES and bayes_opt on test functions"),
        C("experiment", "follow", follow.run,
          [P("seeds", "int", 15, "seeds per method and car", low=1),
           P("quick", "bool", False, "1 seed, 6 evaluations, 50 ms substeps (a smoke test)"),
           P("sim", "str", "numpy", "vehicle model", choices=("numpy", "pybullet"))],
          doc="learning to drive on two cars (Fig. 4.1/4.2): GP search vs random search and CMA-ES"),
    ]
