"""The Monte Carlo's samples in batches: one fixed sample, or batches until the question is decided.

``[validation.question] stop_when_decided`` off (the default, and always
with ``--samples N``): one batch of ``[validation.monte_carlo] samples``.
On (``--until-decided``): the question's batch schedule
(:func:`twin.validation.question.looks`), the question looked at after each
batch (:class:`twin.validation.question.Question`), the run stopped at the
first look where every design is decided. Each batch's samples already in the
checkpoint are read back, the others computed in chunks
(:func:`twin.validation.montecarlo.chunk_tasks`) and checkpointed: since the
looks depend on the records only, a resumed run stops at the same look with
the same samples, and its records are those of a fixed run of as many samples.
"""

from __future__ import annotations

from twin.engine.sweep import Task, run_tasks
from twin.scenario import Scenario
from twin.validation import tasks as work
from twin.validation.montecarlo import chunk_tasks, sample_key
from twin.validation.question import Question, looks


def sample_batches(scenario: Scenario) -> list[range]:
    """The sample indices in the batches they run in (module docstring)."""
    q = scenario.validation.question
    if not q.stop_when_decided:
        return [range(scenario.validation.monte_carlo.samples)]
    ends = looks(q)
    return [range(a, b) for a, b in zip((0,) + ends[:-1], ends)]


def planned_chunks(scenario: Scenario, designs) -> int:
    """The executor tasks of every batch, were none resumed and the question never decided."""
    return sum(len(chunk_tasks(scenario, designs, b)) for b in sample_batches(scenario))


def _batch(scenario, designs, executor, indices: range, *, checkpoint, stored, progress, counts) -> list[dict]:
    """The records of the samples ``indices``: those of the checkpoint, the others computed."""
    missing = [i for i in indices if sample_key(i) not in stored]
    tasks = [Task(work.chunk_task, t, tuple(sample_key(i) for i in t.indices),
                  f"Monte Carlo: samples {t.indices[0]}..{t.indices[-1]}")
             for t in chunk_tasks(scenario, designs, missing)]
    planned = len(chunk_tasks(scenario, designs, indices))
    progress.total += max(0, len(tasks) - planned)  # resumed samples may chunk differently
    progress.skip(planned - len(tasks), "Monte Carlo chunks")
    found = run_tasks(executor, tasks, checkpoint=checkpoint, progress=progress, counts=counts)
    counts.resumed += len(indices) - len(missing)
    return [found[k] if k in found else stored[k] for k in map(sample_key, indices)]


def run_samples(scenario: Scenario, designs, executor, *, checkpoint, stored, progress,
                counts) -> tuple[list[dict], dict | None]:
    """Every record run, in index order, and the question's document (``None`` for a fixed sample)."""
    names = list(designs)
    settings = scenario.validation.question
    question = None
    if settings.stop_when_decided:
        question = Question(names, settings=settings, threshold=scenario.validation.thresholds.mismatch_max_rad,
                            confidence=scenario.validation.statistics.confidence)
    batches = sample_batches(scenario)
    records: list[dict] = []
    for j, batch in enumerate(batches):
        records += _batch(scenario, designs, executor, batch, checkpoint=checkpoint, stored=stored,
                          progress=progress, counts=counts)
        if question is not None and question.add(records):
            later = batches[j + 1:]
            progress.total -= sum(len(chunk_tasks(scenario, designs, b)) for b in later)
            if later:
                progress.note(f"question decided for every design after {len(records)} samples")
            break
    return records, None if question is None else question.to_dict()
