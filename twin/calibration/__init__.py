"""Calibrating the twin to a measured log: the log, the fitted parameters, the fit, the report.

``belt-twin calibrate`` reads a log (:mod:`twin.calibration.log`), fits the
parameters of :mod:`twin.calibration.parameters` with MuJoCo's
system-identification toolbox (:mod:`twin.calibration.fit`), the twin rolled out
by :mod:`twin.calibration.rollout`, and writes the calibrated scenario with its
intervals (:mod:`twin.calibration.report`).
"""
