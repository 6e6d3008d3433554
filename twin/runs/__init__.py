"""Runs: the sampled closed loop on either plant, its trajectory and step metrics, the
twin-minus-reduced gap, and the run folder (``runs.folder``).

May use ``scenario``, ``reduced``, ``plant``, ``design`` and ``controllers``; never a presentation
library (matplotlib, Rerun, PyAV) nor the parts above it (import-linter).
"""
