"""The paper's reduced model: the two-inertia equations with the dead zone and LuGre friction,
its simulator, the linear design model and the inertia polytope (docs/model.md).

May use ``twin.scenario``, numpy and scipy; never MuJoCo nor ``twin.plant`` (import-linter).
"""
