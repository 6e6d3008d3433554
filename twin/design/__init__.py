"""Design: a scenario's design problem assembled in one pass (the design model at the vertices and
on the grids, the plants the loop certificate linearizes, the bristle curves) and handed to
``controllers``; designs read back from a ``controllers.json`` and re-certified.

May use ``scenario``, ``reduced`` and ``controllers``; never MuJoCo, dm_control nor ``twin.plant``
(import-linter), so designing runs without the twin.
"""
