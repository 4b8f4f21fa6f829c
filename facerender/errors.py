"""The project's own error types: every user-facing failure is one of these, never a raw traceback."""


class FacerenderError(Exception):
    """Base class of every error facerender raises on purpose (bad input, bad data, bad state)."""


class FapError(FacerenderError, KeyError):
    """An unknown FAP name or number, with a "did you mean" suggestion where one is close."""

    def __str__(self) -> str:  # KeyError would otherwise repr() the message
        return str(self.args[0]) if self.args else ""


class DomainError(FacerenderError, ValueError):
    """A FAP value outside the chosen domain (standard, cartoon, human)."""


class AlgebraError(FacerenderError, ValueError):
    """A bad operand of an algebra operator (weight, mask, priority, shape)."""
