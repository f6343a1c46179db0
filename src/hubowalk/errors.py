"""Exception types of hubowalk.

Every error a user can cause by what they give us (a plan, a file, an option) derives from
:class:`HubowalkError`; the command line turns these into a one-line message and exit status 2.
"""

from __future__ import annotations


class HubowalkError(Exception):
    """Base class of the errors caused by bad input."""


class PlanError(HubowalkError):
    """A step plan is unreadable, malformed, or has a value out of range.

    Attributes:
        path: the plan file, or ``None`` for a plan built in Python.
        line: 1-based line of the offending node, when known.
        where: the key path of the offending node (``steps[3].stride``), when known.
        reason: the message without its location.
    """

    def __init__(self, reason: str, path: str | None = None, line: int | None = None,
                 where: str | None = None) -> None:
        self.reason = reason
        self.path = path
        self.line = line
        self.where = where
        super().__init__(self._format())

    def _format(self) -> str:
        loc = ""
        if self.path is not None:
            loc = str(self.path)
            if self.line is not None:
                loc += f":{self.line}"
            loc += ": "
        elif self.line is not None:
            loc = f"line {self.line}: "
        key = f"{self.where}: " if self.where else ""
        return f"{loc}{key}{self.reason}"


class LateStepError(HubowalkError):
    """A step was given to the online generator after the moment it had to start."""


class LogError(HubowalkError):
    """An MCAP file is missing, unreadable, or not one that hubowalk wrote."""
