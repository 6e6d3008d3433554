"""Runs: a run's trajectory and step metrics, the twin-minus-reduced mismatch, and the run folder
(``runs.folder``); the closed loop is ``twin.engine``'s, the designs ``twin.design``'s.

May use ``scenario``, ``reduced``, ``plant``, ``design`` and ``controllers``; never a presentation
library (matplotlib, Rerun, PyAV) nor the parts above it (import-linter).
"""
