"""The one error type users see for bad input."""

from __future__ import annotations

import operator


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


def check_int(value: object, field: str, minimum: int = 1) -> int:
    """`value` as an int (NumPy integers allowed), or `LfgError` naming `field` unless it is
    an integer >= `minimum` (a bool is not)."""
    try:
        n = operator.index(value)  # type: ignore[arg-type]
    except TypeError:
        n = None
    if isinstance(value, bool) or n is None or n < minimum:
        raise LfgError(field, f"must be an integer >= {minimum}, got {value!r}")
    return n
