"""The one error carene raises for bad input.

Every command answers bad input with a single line ``error: <file>[:<row>]: <what>`` and
exit status 2 (the command line formats it); library code raises :class:`InputError` with the
file and row it knows, so the message points the user at the line to fix.
"""

from __future__ import annotations


class InputError(ValueError):
    """Bad input from a file a person wrote or exported.

    Parameters
    ----------
    message : str
        What is wrong and what was expected.
    file : str, optional
        The file the input came from.
    row : int, optional
        1-based line (TOML) or data row (CSV, header excluded) of the fault.
    """

    def __init__(self, message: str, file: str | None = None, row: int | None = None):
        super().__init__(message)
        self.message = message
        self.file = file
        self.row = row

    def located(self, file: str | None = None, row: int | None = None) -> "InputError":
        """Return the same error with a file (and row) filled in where it had none."""
        return InputError(self.message, self.file or file, self.row if self.row is not None else row)

    def line(self) -> str:
        """The one line the command line prints."""
        where = self.file or "<input>"
        if self.row is not None:
            where = f"{where}:{self.row}"
        return f"error: {where}: {self.message}"
