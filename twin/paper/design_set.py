"""The one resolver of the designs a command runs: matched, hand-weighted or stored (docs/designs.md).

Every command that runs designs (``design``, ``simulate``, ``validate``,
``reproduce``, ``compare``) calls :func:`resolve_designs` and runs the
:class:`~twin.design.design_set.DesignSet` it returns; the parts below this
layer (``twin.validation``, ``twin.runs``) are handed the set and never
choose designs themselves. It sits here, in the studies' layer, because the
matched designs come from the effort matching of the fair comparison
(:mod:`twin.paper.comparison.matching`).

The matched designs are matched again on every call (the cost per design, LMI and refined
families, is measured in docs/designs.md, "Why no cache"): no stored weight is trusted.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from pathlib import Path

from controllers.registry import default_names
from twin.errors import ParameterError
from twin.design.design_set import HAND, MATCHED, STORED, DesignSet, hand_designs
from twin.scenario import Scenario


def resolve_designs(scenario: Scenario, names: Sequence[str] | None = None, *, stored: str | Path | None = None,
                    allow_uncertified: bool = False, comparison=None, source: str | None = None,
                    on_design: Callable[[str, object, float], None] | None = None) -> DesignSet:
    """The designs ``names`` (the registry's default controllers if ``None``) a command runs for ``scenario``.

    Parameters
    ----------
    stored
        ``--design FILE``: the designs of that ``controllers.json``, their loop
        certificates recomputed (:func:`twin.design.stored_designs.load_designs`).
        Otherwise the scenario's ``[comparison] reproduce_designs``: ``"matched"``
        (the effort-matched designs) or ``"hand"`` (the ``[design]`` weights).
    allow_uncertified
        ``--allow-uncertified``: a stored design whose loop is not certified
        runs (flagged) instead of being refused; only with ``stored`` (a
        designed set is never refused: its uncertified designs run flagged).
    comparison
        A :class:`~twin.paper.comparison.study.Comparison` already run on
        ``scenario``: its matched designs are taken instead of matching again.
    source
        ``"matched"`` or ``"hand"`` instead of the scenario's choice (``compare``:
        its designs are the matched ones by definition).
    on_design
        ``on_design(name, design, seconds)`` after each design is made.

    Raises
    ------
    ParameterError
        Bad input: ``allow_uncertified`` without ``stored``; a stored file that does not fit or whose loop is refused,
        a specification that cannot be designed, a budget that cannot be matched.
    """
    if allow_uncertified and stored is None:
        from twin.design.stored_designs import ALLOW_OPTION, DESIGN_OPTION

        raise ParameterError(ALLOW_OPTION, True, f"{DESIGN_OPTION} FILE with it: it lets a stored design whose loop "
                                                 f"is not certified run; designed sets run (flagged) without it")
    names = default_names() if names is None else tuple(names)
    if stored is not None:
        from twin.design.stored_designs import load_designs

        designs = load_designs(stored, scenario, names=names, allow_uncertified=allow_uncertified)
        return DesignSet(STORED, designs, origin=str(stored), allow_uncertified=allow_uncertified)
    if (source or scenario.comparison.reproduce_designs) == HAND:
        return hand_designs(scenario, names, on_design=on_design)
    designs = {}
    for name in names:
        start = time.perf_counter()
        if comparison is not None:
            designs[name] = comparison.designs[name].design
        else:  # a final design: with its loop's margins, as the comparison's matched designs carry them
            from twin.design.loop_models import with_margins
            from twin.paper.comparison.matching import match_design

            designs[name] = with_margins(scenario, match_design(scenario, name).design)
        if on_design is not None:
            on_design(name, designs[name], time.perf_counter() - start)
    return DesignSet(MATCHED, designs)
