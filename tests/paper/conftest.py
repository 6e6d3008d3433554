"""The fixture the paper's run-folder tests share (:mod:`support.paper_run`)."""

from __future__ import annotations

import pytest

from support.paper_run import PAPER, PROGRESS
from twin.paper.reproduce import reproduce
from twin.process.progress import Progress


@pytest.fixture(scope="session")
def paper_run(tmp_path_factory):
    """``reproduce`` of :data:`support.paper_run.PAPER` into a temporary folder (HOME temporary while it runs):
    ``(folder, result)``."""
    out = tmp_path_factory.mktemp("runs") / "paper"
    home = tmp_path_factory.mktemp("paper-home")
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("HOME", str(home))
        result = reproduce(PAPER, out, progress=Progress(0, stream=PROGRESS))
    return out, result
