"""hubowalk: plan, simulate and inspect biped walking the way KHR-3 (HUBO) walked.

The library, layer by layer (lower layers never import higher ones):

- :mod:`hubowalk.plan`: YAML step plans to validated :class:`~hubowalk.plan.Step` values;
- :mod:`hubowalk.profiles`, :mod:`hubowalk.crossing`, :mod:`hubowalk.gait`: the paper's
  trajectory generator, online (:class:`~hubowalk.gait.WalkGenerator`) and batch
  (:func:`~hubowalk.gait.generate`);
- :mod:`hubowalk.continuity`: C1 checks;
- :mod:`hubowalk.mcaplog`, :mod:`hubowalk.tables`, :mod:`hubowalk.planlog`: files;
- :mod:`hubowalk.cli`: the command line.
"""

__version__ = "0.1.0"

from .errors import HubowalkError, LateStepError, LogError, PlanError
from .plan import Plan, Step, load_plan, parse_plan

__all__ = ["HubowalkError", "LateStepError", "LogError", "PlanError", "Plan", "Step",
           "load_plan", "parse_plan", "__version__"]
