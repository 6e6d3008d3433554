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
        super().__init__(f"{name} = {value!r}: expected {expected}")

    def __reduce__(self):  # picklable: raised in a worker process, re-raised in the caller
        return (type(self), (self.name, self.value, self.expected))

    def within(self, prefix: str) -> "ParameterError":
        """The same error with ``prefix.`` put before the parameter name."""
        return ParameterError(f"{prefix}.{self.name}", self.value, self.expected)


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
