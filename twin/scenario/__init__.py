"""The scenario: every input of a run (plant parameters, inertia box, effects, reference,
integrator, the settings of the designs and of every study) and its TOML file, read and written atomically.

May use ``twin.errors`` and ``controllers.spec``, nothing else of ``twin``. The names of
:mod:`twin.scenario.scenario` are re-exported: ``from twin.scenario import Scenario``.
"""

from twin.scenario.scenario import (LuGreMode, Effects, ReducedOptions, MAX_RUN_STEPS, Scenario,
                                    scenario_to_dict, scenario_from_dict, load_scenario, save_scenario)

__all__ = [
    "LuGreMode", "Effects", "ReducedOptions", "MAX_RUN_STEPS", "Scenario", "scenario_to_dict",
    "scenario_from_dict", "load_scenario", "save_scenario",
]
