"""The errors of the ``controllers`` package.

``controllers`` never imports ``twin``, so it has its own error types. Both
are :class:`ValueError` subclasses:

- :class:`SpecError` is bad input (a weight, a bound, a matrix shape). It has
  the same ``name``, ``value``, ``expected`` attributes as
  ``twin.errors.ParameterError``; ``twin`` converts it into one, so the
  command line turns it into exit code 2.
- :class:`DesignError` is a well-formed specification that cannot be met:
  the LMIs are infeasible, the solver did not reach an optimal solution, a
  residual check or a certificate failed. It names the design and the reason.
"""

from __future__ import annotations


class ControllerError(ValueError):
    """Base class of the errors raised by ``controllers``."""


class SpecError(ControllerError):
    """A specification or input value outside what the synthesis accepts.

    Parameters
    ----------
    name
        Dotted name of the parameter (``hinf.W_u``).
    value
        The offending value.
    expected
        What would have been accepted, in words.
    """

    def __init__(self, name: str, value: object, expected: str):
        self.name = name
        self.value = value
        self.expected = expected
        super().__init__(f"{name} = {value!r}: expected {expected}")

    def __reduce__(self):  # picklable: raised in a worker process, re-raised in the caller
        return type(self), (self.name, self.value, self.expected)

    def within(self, prefix: str) -> "SpecError":
        """The same error with ``prefix.`` put before the parameter name."""
        return SpecError(f"{prefix}.{self.name}", self.value, self.expected)


class DesignError(ControllerError):
    """A design that could not be completed or certified.

    Parameters
    ----------
    design
        Name of the design (``hinf``, ``hinf_backlash``, ``robust_lq``, or the
        name a caller gave).
    reason
        What failed, in words, with the numbers that show it.
    """

    def __init__(self, design: str, reason: str):
        self.design = design
        self.reason = reason
        super().__init__(f"design {design!r}: {reason}")

    def __reduce__(self):
        return type(self), (self.design, self.reason)
