"""One module per ``belt-twin`` subcommand; shared argument helpers here.

Imported only by :mod:`twin.cli` (import-linter); may use every part, each imported only when
its command runs.
"""

from __future__ import annotations

import argparse

from twin.errors import ParameterError
from twin.scenario import Scenario, load_scenario


def add_scenario_argument(parser: argparse.ArgumentParser) -> None:
    """``--scenario FILE``: a scenario TOML; the embedded defaults without it."""
    parser.add_argument("--scenario", metavar="FILE", default=None,
                        help="scenario TOML (default: the embedded paper scenario)")


def scenario_from_args(args: argparse.Namespace) -> Scenario:
    """The scenario named by ``--scenario``, or the embedded defaults.

    An unreadable file is reported under the flag the user typed (``--scenario``);
    a bad value inside it under its key (``design.grid_points``).
    """
    if args.scenario is None:
        return Scenario()
    try:
        return load_scenario(args.scenario)
    except ParameterError as err:
        if err.name != "scenario":
            raise
        raise ParameterError("--scenario", err.value, err.expected) from None


def add_design_argument(parser: argparse.ArgumentParser) -> None:
    """``--design DIR/controllers.json`` and ``--allow-uncertified`` (:mod:`twin.design.stored_designs`)."""
    parser.add_argument("--design", metavar="FILE", default=None,
                        help="run the designs of this controllers.json (written by design, compare or "
                             "reproduce) instead of designing; its state names and sample time must fit "
                             "the scenario, and its loop certificate is recomputed from its gains")
    parser.add_argument("--allow-uncertified", action="store_true",
                        help="with --design: run a stored design whose recomputed loop certificate fails (or "
                             "disagrees with the stored one) instead of refusing it; every output flags it as "
                             "not certified (refused without --design)")


def designs_from_args(args: argparse.Namespace, scenario: Scenario, names=None, *, on_design=None):
    """The design set the command runs (:func:`twin.paper.design_set.resolve_designs`; docs/designs.md).

    ``--design`` and ``--allow-uncertified`` where the command has them; else the
    scenario's ``[comparison] reproduce_designs`` (matched or hand).
    """
    from twin.paper.design_set import resolve_designs

    return resolve_designs(scenario, names, stored=getattr(args, "design", None),
                           allow_uncertified=getattr(args, "allow_uncertified", False), on_design=on_design)
