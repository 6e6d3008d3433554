"""Model-mismatch validation: how far the reduced model is from the twin, and why.

May use ``engine``, ``runs`` and everything below them, ``review`` and ``presentation``; its settings are the
scenario's ``[validation]`` section (:mod:`twin.scenario.validation_settings`).

``belt-twin validate`` (:func:`twin.validation.run.validate`) in four parts:

1. :mod:`~twin.validation.consistency`: the twin with every extra effect off
   against the reduced linear model, by linearization and in closed loop.
2. :mod:`~twin.validation.budget`: each physical effect switched on alone,
   then all together; its share of the load-angle mismatch per controller and case.
3. :mod:`~twin.validation.montecarlo`: perturbed plants
   (:mod:`~twin.validation.sampling`) on the twin, judged
   (:mod:`~twin.validation.outcome`) and compared with the reduced model's
   prediction (:mod:`~twin.engine.reduced_batch`); its answer as statistics
   (:mod:`~twin.validation.mismatch_statistics`, the math in
   :mod:`~twin.validation.statistics`); the samples run in batches
   (:mod:`~twin.validation.batches`) until the question is decided
   (:mod:`~twin.validation.question`) when asked to.
4. :mod:`~twin.validation.thresholds`: the verdicts and the exit code, from
   the scenario's ``[validation]`` section (:mod:`~twin.scenario.validation_settings`).

The runs are the engine's (:func:`twin.engine.backends.run_batch`), as tasks
(:mod:`~twin.validation.tasks`) on any ``concurrent.futures`` executor
(:mod:`twin.process.executors`, :mod:`twin.engine.sweep`), resumable
(:mod:`twin.engine.checkpoint`); :mod:`~twin.validation.report` and
:mod:`~twin.validation.figures` present them.

The package itself imports nothing; its settings are the scenario's
``[validation]`` section (:mod:`twin.scenario.validation_settings`).
"""
