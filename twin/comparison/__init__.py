"""The paper's three designs compared fairly: at equal effort, along trade-off fronts.

- :mod:`twin.comparison.settings` -- the scenario's ``[comparison]`` section;
- :mod:`twin.comparison.family` -- the one-parameter family of each design;
- :mod:`twin.comparison.matching` -- tuning ``W_e`` to the torque budget (root search);
- :mod:`twin.comparison.front` -- trade-off fronts and the backlash sensitivity;
- :mod:`twin.comparison.study` -- the whole comparison and ``comparison.json``;
- :mod:`twin.comparison.presentation` -- the front figure and the report section.

Only :mod:`~twin.comparison.settings` is imported by :mod:`twin.scenario`;
the rest imports the physics and synthesis stack.
"""
