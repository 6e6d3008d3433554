"""The one error type for bad input: it names the parameter, the value and what was expected."""

from __future__ import annotations


class ParameterError(ValueError):
    """A parameter has a value outside what the model accepts.

    Parameters
    ----------
    name
        Dotted name of the parameter as the user wrote it (``plant.K_L``).
    value
        The offending value.
    expected
        What would have been accepted, in words (``a finite number > 0``).
    """

    def __init__(self, name: str, value: object, expected: str):
        self.name = name
        self.value = value
        self.expected = expected
        super().__init__(f"{name} = {written(value)}: expected {expected}")

    def __reduce__(self):  # picklable: raised in a worker process, re-raised in the caller
        return (type(self), (self.name, self.value, self.expected))

    def within(self, prefix: str) -> "ParameterError":
        """The same error with the parameter named inside the section ``prefix``.

        One prefix per setting: a name that already starts with the section's last
        parts (a section that names its own fields, ``comparison.budget_fraction``
        within ``comparison``, ``loop.grid_points`` within ``design.loop``) is not
        prefixed with them again.
        """
        return ParameterError(qualified(prefix, self.name), self.value, self.expected)


def qualified(prefix: str, name: str) -> str:
    """``prefix.name`` without repeating the parts of ``prefix`` that ``name`` starts with."""
    if not prefix:
        return name
    outer, inner = prefix.split("."), name.split(".")
    for k in range(min(len(outer), len(inner) - 1), 0, -1):
        if outer[-k:] == inner[:k]:
            return ".".join(outer[:-k] + inner)
    return f"{prefix}.{name}"


def written(value: object) -> str:
    """``value`` as a person writes it: ``nan``, ``0.25``, ``[1.0, 2.0]``, ``'text'``; never a numpy repr.

    A numpy scalar prints as the Python number it holds (``np.float64(nan)`` as ``nan``), an
    array as the list of its numbers; lists, tuples and dicts element by element.
    """
    if type(value).__module__ == "numpy":  # numpy is not imported here: errors stays light
        tolist = getattr(value, "tolist", None)
        if tolist is not None:
            value = tolist()  # a scalar's Python number, an array's nested list
    if isinstance(value, list):
        return "[" + ", ".join(written(v) for v in value) + "]"
    if isinstance(value, tuple):
        return "(" + ", ".join(written(v) for v in value) + ("," if len(value) == 1 else "") + ")"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{written(k)}: {written(v)}" for k, v in value.items()) + "}"
    return repr(value)


def require_positive(name: str, value: float) -> None:
    """Raise :class:`ParameterError` unless ``value`` is a finite number > 0."""
    require_finite(name, value)
    if not value > 0:
        raise ParameterError(name, value, "a finite number > 0")


def require_nonnegative(name: str, value: float) -> None:
    """Raise :class:`ParameterError` unless ``value`` is a finite number >= 0."""
    require_finite(name, value)
    if not value >= 0:
        raise ParameterError(name, value, "a finite number >= 0")


def require_finite(name: str, value: float) -> None:
    """Raise :class:`ParameterError` unless ``value`` is a finite real number."""
    import math

    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ParameterError(name, value, "a finite real number")
    if not math.isfinite(value):
        raise ParameterError(name, value, "a finite real number")


def require_range(name: str, value: tuple[float, float]) -> None:
    """Raise unless ``value`` is a pair ``(low, high)`` of numbers > 0 with ``low <= high``."""
    if not isinstance(value, (tuple, list)) or len(value) != 2:
        raise ParameterError(name, value, "a pair [low, high]")
    require_positive(f"{name}[0]", value[0])
    require_positive(f"{name}[1]", value[1])
    if value[0] > value[1]:
        raise ParameterError(name, tuple(value), "low <= high")


class RunDiverged(RuntimeError):
    """A closed-loop run left the physical range; ``time`` and ``cause`` say when and why.

    The command line answers it with one line and exit code 3
    (:data:`DIVERGED_EXIT_CODE`); the run folder is not written.
    """

    def __init__(self, *, label: str, time: float, cause: str):
        self.label, self.time, self.cause = label, time, cause
        super().__init__(f"run {label} diverged at t = {time:.4f} s: {cause}")


#: Exit code of a command whose simulation diverged (0 ok, 1 a threshold failed, 2 bad input).
DIVERGED_EXIT_CODE = 3
