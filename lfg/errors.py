"""The one error type users see for bad input."""

from __future__ import annotations


class LfgError(ValueError):
    """Bad input: names the offending field and what is allowed.

    The CLI turns it into a one-line message and exit code 2.
    """

    def __init__(self, field: str, message: str) -> None:
        self.field = field
        super().__init__(f"{field}: {message}")


def require(condition: bool, field: str, message: str) -> None:
    """Raise `LfgError(field, message)` unless `condition` holds."""
    if not condition:
        raise LfgError(field, message)
