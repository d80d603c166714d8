"""Exceptions that carry a message meant for the user."""


class SpecError(ValueError):
    """A problem or solver file is malformed; the message names the field."""


class SolveError(RuntimeError):
    """A solver failed; the message carries the solver's own status."""

    def __init__(self, message, status=None, stats=None):
        super().__init__(message)
        self.status = status
        self.stats = stats or {}
