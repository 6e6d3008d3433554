"""Calibrating the twin to a measured log: the log, the fitted parameters, the fit, the report.

May use ``plant``, ``runs`` and everything below them; its settings are the scenario's
``[calibration]`` section (:mod:`twin.scenario.calibration_settings`).

``belt-twin calibrate`` reads a log (:mod:`twin.calibration.log`), fits the
parameters of :mod:`twin.calibration.parameters` with MuJoCo's
system-identification toolbox (:mod:`twin.calibration.fit`), the twin rolled out
by :mod:`twin.engine.rollout`, and writes the calibrated scenario with its
intervals (:mod:`twin.calibration.report`).
"""
