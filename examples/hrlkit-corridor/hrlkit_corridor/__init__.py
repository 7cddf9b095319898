"""hrlkit-corridor: an example plugin package (see docs/plugin-guide.md).

Through the ``hrlkit`` entry-point group (``hrlkit_corridor.plugin``) it adds
to hrlkit: two simulators (``corridor``, a key-and-door corridor; ``slide``, a
puck to stop on a mark, which runs batches of episodes), a learner
(``sarsa``), a termination (``at_cell``), a policy (``pd``), a behaviour of
hard-coded tasks (``push``, which finds its policy through ``ctx.registry``)
and a command (``hrlkit corridor``). ``corridor.yaml`` is a MAXQ hierarchy
of the corridor; ``slide.yaml`` trains the push with hrlkit's own active
policy search, which evaluates whole batches through ``Slide.run_batch``.
"""

from .corridor import Corridor
from .sarsa import Sarsa
from .slide import PD, Push, Slide

__all__ = ["Corridor", "Sarsa", "PD", "Push", "Slide"]
