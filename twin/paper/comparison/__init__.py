"""The paper's three designs compared fairly: at equal effort, along trade-off fronts.

May use ``engine``, ``process`` (its executors), ``runs`` and everything below them, and
``presentation``; its settings are the scenario's ``[comparison]`` section
(:mod:`twin.scenario.comparison_settings`).

- :mod:`twin.scenario.comparison_settings` -- the scenario's ``[comparison]`` section;
- :mod:`twin.paper.comparison.family` -- the one-parameter family of each design;
- :mod:`twin.paper.comparison.matching` -- tuning ``W_e`` to the torque budget (root search);
- :mod:`twin.paper.comparison.effort` -- a run's effort: peak torque, torque energy, saturation;
- :mod:`twin.paper.comparison.front` -- trade-off fronts and the backlash sensitivity;
- :mod:`twin.paper.comparison.study` -- the whole comparison and ``comparison.json``;
- :mod:`twin.paper.comparison.presentation` -- the front figure and the report section.

The settings live with the scenario (which loads without this package);
the modules here import the physics and synthesis stack.
"""
