"""The stopping rule: decided correctly at its confidence on synthetic streams; a run stops once decided and
resumes to the same answer."""

# its module-scoped fixture is built once: the whole file runs on one xdist worker (pyproject.toml)

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy import stats

from twin.design.design_set import hand_designs
from twin.errors import ParameterError
from twin.process.progress import Progress
from twin.scenario import Scenario, load_scenario
from twin.scenario.validation_settings import QuestionSettings
from twin.validation.batches import sample_batches
from twin.validation.question import Question, question_verdicts
from twin.validation.run import VALIDATION_FILE, validate, with_overrides
from twin.validation.statistics import batch_schedule, decide, one_sided_bounds

pytestmark = pytest.mark.xdist_group("validation_question")

ALPHA = 0.05
LOOKS = batch_schedule(128, 1024)
REPS = 4000


def _wrong_rate(p: float, limit: float, level: float, seed: int) -> tuple[float, float]:
    """Over REPS Bernoulli(p) streams looked at LOOKS: the fraction decided wrongly, and decided at all."""
    rng = np.random.default_rng(seed)
    increments = rng.binomial(np.diff((0,) + LOOKS), p, size=(REPS, len(LOOKS)))
    k = np.cumsum(increments, axis=1)
    # the bounds depend on (k, n) only: tabulate them once per look
    wrong = decided = 0
    for row in k:
        for kj, n in zip(row, LOOKS):
            decision, _, _ = _decide_cached(int(kj), n, limit, level)
            if decision != "undecided":
                decided += 1
                wrong += (decision == "below") != (p < limit) or p == limit
                break
    return wrong / REPS, decided / REPS


_cache: dict = {}


def _decide_cached(k, n, limit, level):
    key = (k, n, limit, level)
    if key not in _cache:
        _cache[key] = decide(k, n, limit=limit, level=level)
    return _cache[key]


def test_the_one_sided_bounds_are_clopper_pearsons():
    low, high = one_sided_bounds(3, 200, 0.01)
    assert high == pytest.approx(stats.beta.ppf(0.99, 4, 197), rel=1e-9)
    assert low == pytest.approx(stats.beta.ppf(0.01, 3, 198), rel=1e-9)
    assert one_sided_bounds(0, 512, ALPHA / 8)[1] == pytest.approx(1 - (ALPHA / 8) ** (1 / 512), rel=1e-9)


def test_the_schedule_ends_at_the_cap():
    assert LOOKS == (128, 256, 384, 512, 640, 768, 896, 1024)
    assert batch_schedule(100, 250) == (100, 200, 250)


def test_no_exceedance_decides_one_percent_below_after_512_samples():
    level = ALPHA / len(LOOKS)
    first = next(n for n in LOOKS if decide(0, n, limit=0.01, level=level)[0] == "below")
    assert first == 512  # 1 - (0.05 / 8)**(1 / n) < 0.01 first at n = 512 (505.3 exactly)


@pytest.mark.parametrize("p", [0.01, 0.02, 0.005])
def test_on_synthetic_streams_the_rule_decides_wrongly_at_most_at_its_level(p):
    wrong, _ = _wrong_rate(p, 0.01, ALPHA / len(LOOKS), seed=int(p * 1e4))
    # at p = limit every decision is wrong: the hardest case; 3 sigma above alpha would be 0.06
    assert wrong <= ALPHA + 3 * np.sqrt(ALPHA * (1 - ALPHA) / REPS)


def test_the_same_looks_without_the_union_bound_decide_wrongly_too_often():
    # the check the correction answers: each look at the full alpha, the stream at the limit
    wrong, _ = _wrong_rate(0.01, 0.01, ALPHA, seed=1)
    assert wrong > ALPHA + 3 * np.sqrt(ALPHA * (1 - ALPHA) / REPS)


def test_far_from_the_limit_it_decides_at_the_first_looks():
    wrong, decided = _wrong_rate(0.0, 0.01, ALPHA / len(LOOKS), seed=2)
    assert wrong == 0 and decided == 1
    wrong, decided = _wrong_rate(0.05, 0.01, ALPHA / len(LOOKS), seed=3)
    assert wrong == 0 and decided == 1


def test_samples_is_a_fixed_sample_and_until_decided_runs_the_schedule():
    base = Scenario()
    on = with_overrides(base, until_decided=True)
    assert on.validation.question.stop_when_decided
    assert [(b.start, b.stop) for b in sample_batches(on)][:2] == [(0, 128), (128, 256)]
    assert sample_batches(on)[-1].stop == 1024
    fixed = with_overrides(on, samples=40)  # a scenario that stops when decided, --samples 40: fixed
    assert not fixed.validation.question.stop_when_decided and sample_batches(fixed) == [range(40)]
    with pytest.raises(ParameterError, match="no --samples with --until-decided"):
        with_overrides(base, samples=40, until_decided=True)
    with pytest.raises(ParameterError, match="at most max_samples"):
        QuestionSettings(batch_samples=200, max_samples=100)


def _records(n: int, above: dict[str, float]) -> list[dict]:
    """``n`` records; design ``d``'s max mismatch is above 0.1 rad on every ``1 / above[d]``-th sample."""
    return [{"controllers": {d: {"mismatch": {"max_rad": 0.2 if rate and i % round(1 / rate) == 0 else 0.01,
                                              "rms_rad": 0.005}} for d, rate in above.items()}} for i in range(n)]


def test_a_design_decided_above_fails_and_one_never_decided_is_undecided():
    settings = QuestionSettings(stop_when_decided=True, exceedance_limit=0.01, batch_samples=200, max_samples=600)
    question = Question(["clean", "bad", "near"], settings=settings, threshold=0.1, confidence=0.95)
    rates = {"clean": 0.0, "bad": 0.1, "near": 0.01}
    decided = [question.add(_records(n, rates)) for n in (200, 400, 600)]
    doc = question.to_dict()
    assert decided == [False, False, False] and doc["stopped_at"] == 600 and not doc["decided"]
    assert doc["controllers"]["bad"]["decision"] == "above" and doc["controllers"]["bad"]["decided_at"] == 200
    # 0 of n below 1 % at 0.05 / 3 per look: 1 - (0.05 / 3)**(1 / n) < 0.01 first at n = 408, the look at 600
    assert doc["controllers"]["clean"]["decision"] == "below" and doc["controllers"]["clean"]["decided_at"] == 600
    assert doc["controllers"]["near"]["decision"] == "undecided" and doc["controllers"]["near"]["exceedances"] == 6
    verdicts = {v.subject: v for v in question_verdicts(doc, ["clean", "bad", "near"])}
    assert verdicts["clean"].holds is True and verdicts["clean"].value < 0.01
    assert verdicts["bad"].holds is False and verdicts["bad"].value > 0.01
    assert verdicts["near"].holds is None and "undecided after 600 samples" in verdicts["near"].detail
    # it ran: "undecided", never "not run" (that word is for a check that did not run)
    assert verdicts["near"].outcome == "undecided" and verdicts["near"].to_dict()["outcome"] == "undecided"
    assert "not run" not in verdicts["near"].detail and verdicts["clean"].outcome == "holds"
    from twin.validation.summary import verdict_line
    from twin.presentation.summary import OUTCOME_WORDS

    assert OUTCOME_WORDS[verdict_line(verdicts["near"].to_dict()).holds] == "undecided"


# ------------------------------------------------------------------ a run that stops when decided, and resumes

SEQUENTIAL = """
name = "tiny"
duration = 0.15

[comparison]
reproduce_designs = "hand"

[validation.monte_carlo]
seed = 3
chunk_size = 8

[validation.question]
stop_when_decided = true
exceedance_limit = 0.2
batch_samples = 16
max_samples = 128
"""


class _StopAfter(Progress):
    """A silent progress display that raises KeyboardInterrupt (Ctrl-C) once ``chunks`` Monte Carlo chunks finished."""

    def __init__(self, chunks: int):
        super().__init__(0, enabled=False)
        self.chunks = chunks

    def step(self, what, *, seconds=None):
        super().step(what, seconds=seconds)
        if what.startswith("Monte Carlo"):
            self.chunks -= 1
            if self.chunks == 0:
                raise KeyboardInterrupt


@pytest.fixture(scope="module")
def sequential(tmp_path_factory):
    """The tiny scenario stopping once decided: run whole; interrupted after 3 chunks of 8 samples; resumed."""
    folder = tmp_path_factory.mktemp("question")
    (folder / "scenario.toml").write_text(SEQUENTIAL)
    scenario = load_scenario(folder / "scenario.toml")
    designs = hand_designs(scenario)
    with pytest.MonkeyPatch.context() as env:  # Rerun writes under HOME: a temporary one
        for var in ("HOME", "XDG_CACHE_HOME", "XDG_CONFIG_HOME", "XDG_DATA_HOME"):
            env.setenv(var, str(folder / "home" / var.lower()))
        whole = validate(scenario, folder / "whole", designs=designs, workers=2)
        with pytest.raises(KeyboardInterrupt):
            validate(scenario, folder / "resumed", designs=designs, workers=2, progress=_StopAfter(3))
        interrupted = (folder / "resumed").exists(), sorted(folder.glob(".resumed.validate-*.resume"))
        resumed = validate(scenario, folder / "resumed", designs=designs, workers=2)
    return whole, interrupted, resumed


def test_the_run_stops_at_the_first_look_where_every_design_is_decided(sequential):
    whole, _, _ = sequential
    doc = json.loads((whole.path / VALIDATION_FILE).read_text())
    q = doc["question"]
    # 0 of n above 0.1 rad: 1 - (0.05 / 8)**(1 / n) < 0.2 first at n = 23: the look at 32, not at 16
    assert q["schedule"] == [16, 32, 48, 64, 80, 96, 112, 128] and q["stopped_at"] == 32 and q["decided"]
    assert [look["samples"] for look in q["looks"]] == [16, 32]
    assert doc["monte_carlo"]["samples"] == len(doc["monte_carlo"]["records"]) == 32
    for name in doc["controllers"]:
        c = q["controllers"][name]
        assert (c["decision"], c["decided_at"], c["exceedances"]) == ("below", 32, 0)
        assert c["high"] == pytest.approx(1 - (0.05 / 8) ** (1 / 32), rel=1e-9)
    verdicts = [v for v in doc["verdicts"] if v["check"] == "question.exceedance"]
    assert len(verdicts) == 3 and all(v["holds"] for v in verdicts)
    assert "### The question: P(max_rad > 0.1 rad) < 0.2" in (whole.path / "report.md").read_text()


def test_an_interrupted_run_resumes_to_the_same_answer_and_sample_count(sequential):
    whole, (folder_left, checkpoints), resumed = sequential
    assert not folder_left and len(checkpoints) == 1  # no half-written folder; its finished results kept
    assert (resumed.path / VALIDATION_FILE).read_bytes() == (whole.path / VALIDATION_FILE).read_bytes()
    assert resumed.computed == 8 and resumed.resumed == whole.computed - 8  # 3 chunks of 8 were finished
