"""Error types of rocketfmu (standard library only: the core raises them too).

Every message names the parameter or file, the value and what is allowed.
"""

from __future__ import annotations


class RocketfmuError(ValueError):
    """Base of the errors a user's input can cause; the CLI prints it on one line and exits 2."""


class ConfigError(RocketfmuError):
    """One or more invalid settings, all collected before raising.

    problems: each a sentence naming the field, the value and what is allowed.
    """

    def __init__(self, problems, source: str | None = None):
        if isinstance(problems, str):
            problems = [problems]
        self.problems = list(problems)
        self.source = source
        prefix = f"{source}: " if source else ""
        super().__init__(prefix + "; ".join(self.problems))


class DataFileError(RocketfmuError):
    """A malformed input file; names the file, and the line and column where known."""

    def __init__(self, path, message: str, line: int | None = None, column: str | int | None = None):
        self.path = str(path)
        self.line = line
        self.column = column
        where = self.path
        if line is not None:
            where += f", line {line}"
        if column is not None:
            where += f", column {column}"
        super().__init__(f"{where}: {message}")


class DataWarning(UserWarning):
    """Damaged but usable input was read: the message says what was dropped or changed.

    The CLI prints each on one line as ``rocketfmu: warning: ...``; library users see an
    ordinary Python warning (filter it with the warnings module).
    """


def warn(message: str) -> None:
    """Emit a DataWarning (stacklevel: the caller of the reader that calls this)."""
    import warnings

    warnings.warn(message, DataWarning, stacklevel=3)
