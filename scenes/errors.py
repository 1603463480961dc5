"""The one base class of every user-facing error.

A command-line run that raises a `UserError` prints its message as one line
and exits with status 2; anything else is a bug and keeps its traceback.
Each layer derives its own errors from it (an unknown category, a bad scene
file, a missing checkpoint, a corrupted frame, ...), so a new error type
cannot be forgotten by the CLI's error handling.
"""


class UserError(Exception):
    """Bad input or a missing resource, described so the user knows what to do."""
