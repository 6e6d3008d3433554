"""The simulation engine: a sampled controller in closed loop with the twin or the reduced model.

May use ``runs`` (the trajectory, the bristle curves), ``plant``, ``reduced``, ``scenario``,
``process``, ``errors``, ``controllers``, MuJoCo, dm_control and (the ``gpu`` extra) MuJoCo Warp;
never a study, a presentation
library or the parts above it (import-linter). Every study runs its closed loops through it:

- :mod:`~twin.engine.plants`: one plant interface (:class:`~twin.engine.plants.Plant`), implemented
  by the MuJoCo twin and by the reduced model; :mod:`~twin.engine.loop`: the loop settings
  every backend runs with;
- :mod:`~twin.engine.scalar`: one run (:func:`~twin.engine.scalar.run_closed_loop`) on either plant;
  :mod:`~twin.engine.batch`: many twin runs stepped together by ``mujoco.batch``;
  :mod:`~twin.engine.warp_backend`: the same runs as MuJoCo Warp worlds, on a GPU where there is one;
  :mod:`~twin.engine.backends`: the closed-loop API over them (:func:`~twin.engine.backends.run_batch`),
  a backend registry a further backend joins without touching the studies;
- :mod:`~twin.engine.reduced_batch`: the reduced linear model's prediction for many plants at once;
- :mod:`~twin.engine.sweep` and :mod:`~twin.engine.checkpoint`: tasks on any executor
  (:mod:`twin.process.executors`), finished results persisted so that an interrupted sweep resumes;
- :mod:`~twin.engine.environment`: the dm_control environment on the twin.

The package itself imports nothing.
"""
