"""The controller registry: every controller the tool knows, by name, in one place.

A controller is one module of :mod:`controllers.kinds` that defines a
:class:`ControllerKind` ``KIND``: its name, its specification class, the plant
states its law feeds back, its synthesis, the hook that makes the member of its
one-parameter effort family, its colour and whether the commands run it by
default. :data:`BUILTIN_KINDS` lists those modules; adding a controller is its
module and one line there (its ``[design.<name>]`` section is a field of
:class:`~controllers.spec.DesignSpec`; a controller registered at run time by
:func:`register` takes its specification from its ``default_spec``).

Nothing outside this registry branches on a controller's name: the parts that
differ between controllers ask the kind (its ``plant_states``, its ``synthesize``).
"""

from __future__ import annotations

import contextlib
import importlib
from collections.abc import Callable
from dataclasses import dataclass

from controllers.errors import SpecError
from controllers.states import FRICTION_NAMES

#: The built-in controllers, one module of :mod:`controllers.kinds` each, in the order the tool lists them.
BUILTIN_KINDS = ("hinf", "hinf_backlash", "robust_lq", "pid")


@dataclass(frozen=True)
class ControllerKind:
    """One controller: what the tool needs to design it, run it, match it and draw it.

    Attributes
    ----------
    name
        Its name everywhere: ``[design.<name>]``, ``controllers.json``, the run folder.
    spec_type
        The class of its specification (``HinfSpec``, ``LQSpec``, ``PIDSpec``, ...).
    plant_states
        The plant states its law feeds back, in order (``x_e`` is these then ``int_e``):
        the rigid four, or the rigid four and the bristle states ``z_d, z_l``.
    synthesize
        ``synthesize(kind, spec, design_spec, **problem) -> Design``: the keyword
        arguments of :func:`controllers.design.design` after ``spec``.
    family_spec
        ``family_spec(own, *, W_e, W_x, W_x_friction, W_u, bristle_feedback,
        friction_free_vertices, refine) -> spec``: the member ``W_e`` of its
        one-parameter effort family (the effort-matched comparison), from its
        own specification ``own`` and the comparison's common settings.
    colour
        Hex colour of its curves and rows (:mod:`twin.presentation.palette` reads it).
    description
        One line: what it is.
    by_default
        Whether the commands that run "the designs" (``design``, ``simulate``,
        ``reproduce``, ``validate``) run it when no name is given; the effort-matched
        comparison runs every registered controller.
    paper
        One of the paper's designs, whose claims ``reproduce`` and ``compare`` judge.
    default_spec
        Its specification when :class:`~controllers.spec.DesignSpec` has no field of its name.
    check_spec
        ``check_spec(spec)`` raises :class:`~controllers.errors.SpecError` for a
        specification this controller cannot use (beyond its class's own checks).
    """

    name: str
    spec_type: type
    plant_states: tuple[str, ...]
    synthesize: Callable
    family_spec: Callable
    colour: str
    description: str
    by_default: bool = True
    paper: bool = False
    default_spec: Callable | None = None
    check_spec: Callable | None = None

    @property
    def friction_states(self) -> bool:
        """Whether its law feeds back the bristle states (its design model has them, its observer builds them)."""
        return set(FRICTION_NAMES) <= set(self.plant_states)


_KINDS: dict[str, ControllerKind] = {}
_LOADED = False


def _load() -> dict[str, ControllerKind]:
    global _LOADED
    if not _LOADED:
        _LOADED = True
        builtin = {n: importlib.import_module(f"controllers.kinds.{n}").KIND for n in BUILTIN_KINDS}
        extra = dict(_KINDS)
        _KINDS.clear()
        _KINDS.update(builtin)
        _KINDS.update(extra)
    return _KINDS


def register(kind: ControllerKind) -> ControllerKind:
    """Add ``kind`` to the registry (after the built-in controllers); a name is registered once."""
    if not isinstance(kind, ControllerKind):
        raise SpecError("kind", type(kind).__name__, "a controllers.registry.ControllerKind")
    if not kind.name.isidentifier():
        raise SpecError("kind.name", kind.name, "a name made of letters, digits and underscores")
    if kind.name in _load():
        raise SpecError("kind.name", kind.name, "a name not yet registered (" + ", ".join(_KINDS) + ")")
    _KINDS[kind.name] = kind
    return kind


def unregister(name: str) -> None:
    """Remove a controller registered with :func:`register` (a built-in one stays)."""
    if name in BUILTIN_KINDS:
        raise SpecError("name", name, "a controller registered at run time, not a built-in one")
    _load().pop(name, None)


@contextlib.contextmanager
def registered(kind: ControllerKind):
    """``with registered(kind):`` the controller ``kind`` is registered inside the block, and only there."""
    register(kind)
    try:
        yield kind
    finally:
        unregister(kind.name)


def runtime_kinds() -> tuple[ControllerKind, ...]:
    """The controllers registered at run time (not built in), for a worker process to :func:`adopt`."""
    return tuple(k for n, k in _load().items() if n not in BUILTIN_KINDS)


def adopt(kinds) -> None:
    """Register in this process the ``kinds`` another process registered at run time (those not yet here).

    A kind registered with :func:`register` lives in its process; the process pools
    (:func:`twin.process.executors.open_executor`) hand their workers the parent's
    :func:`runtime_kinds` so that its synthesis and hooks must be picklable (functions
    of a module, ``functools.partial``; not a lambda).
    """
    for kind in kinds:
        if kind.name not in _load():
            register(kind)


def controller_kind(name: str) -> ControllerKind:
    """The registered controller ``name``.

    Raises
    ------
    SpecError
        ``controller``: no controller of that name (the registered names listed).
    """
    kinds = _load()
    if name not in kinds:
        raise SpecError("controller", name, "one of " + ", ".join(kinds))
    return kinds[name]


def controller_names() -> tuple[str, ...]:
    """Every registered controller, built-in ones first, in registration order."""
    return tuple(_load())


def default_names() -> tuple[str, ...]:
    """The controllers the commands run when none is named (``by_default``)."""
    return tuple(n for n, k in _load().items() if k.by_default)


def paper_names() -> tuple[str, ...]:
    """The paper's designs, whose claims are judged."""
    return tuple(n for n, k in _load().items() if k.paper)
