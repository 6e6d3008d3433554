"""Model-mismatch validation: how far the reduced model is from the twin, and why.

May use ``runs`` and everything below it, ``review`` and ``presentation``; its settings are the
scenario's ``[validation]`` section (:mod:`twin.scenario.validation_settings`).

``belt-twin validate`` (:func:`twin.validation.run.validate`) in four parts:

1. :mod:`~twin.validation.consistency`: the twin with every extra effect off
   against the reduced linear model, by linearization and in closed loop.
2. :mod:`~twin.validation.budget`: each physical effect switched on alone,
   then all together; its share of the load-angle gap per controller and case.
3. :mod:`~twin.validation.montecarlo`: perturbed plants
   (:mod:`~twin.validation.sampling`) on the twin, judged
   (:mod:`~twin.validation.outcome`) and compared with the reduced model's
   prediction (:mod:`~twin.validation.reference`).
4. :mod:`~twin.validation.thresholds`: the verdicts and the exit code, from
   the scenario's ``[validation]`` section (:mod:`~twin.scenario.validation_settings`).

The runs are stepped together by ``mujoco.batch`` (:mod:`~twin.validation.batch`),
as tasks on any ``concurrent.futures`` executor (:mod:`~twin.validation.executors`,
:mod:`~twin.validation.sweep`), resumable (:mod:`~twin.validation.checkpoint`);
:mod:`~twin.validation.report` and :mod:`~twin.validation.figures` present
them, :mod:`~twin.validation.throughput` measures the speed.

The package itself imports nothing; its settings are the scenario's
``[validation]`` section (:mod:`twin.scenario.validation_settings`).
"""
