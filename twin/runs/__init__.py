"""Runs: the controllers designed for a scenario, a run's trajectory and step metrics, the
twin-minus-reduced gap, and the run folder (``runs.folder``); the closed loop is ``twin.engine``'s.

May use ``scenario``, ``reduced``, ``plant`` and ``controllers``; never a presentation library
(matplotlib, Rerun, PyAV) nor the parts above it (import-linter).
"""
