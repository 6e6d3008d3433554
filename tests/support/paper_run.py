"""The paper's scenario as ``reproduce`` runs it by default, run once per test worker.

``tests/paper/conftest.py``'s ``paper_run`` fixture runs it; ``tests/paper/test_reproduce.py``
(the run folder, the README's numbers) and ``tests/paper/test_comparison.py`` (the fair
comparison's files) read the same folder: both files are one xdist group, so one worker runs
the reproduce once for both.
"""

from __future__ import annotations

import io

from twin.scenario import Scenario
from twin.scenario.comparison_settings import ComparisonSettings

#: The default scenario but for the fronts, at two points from 0.5 to 3 times the matched ``W_e``: the fronts
#: do not enter the headline verdicts (the claims are judged on the paper's three matched designs; a design's
#: matching does not depend on the fronts or on the other designs), so the README's list must be this run's to
#: the last digit. The PID baseline is matched beside them, as by default.
PAPER = Scenario(comparison=ComparisonSettings(front_points=2, front_span=(0.5, 3.0)))

#: The ``paper_run`` fixture's progress lines.
PROGRESS = io.StringIO()
