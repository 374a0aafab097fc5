"""The errors a user's mistake raises.

A :class:`UserError` is a mistake in the user's input (a bad file, a bad value): the command line
prints it as one line naming the file and the element, and exits with status 2. Anything else that
escapes a command is a bug and keeps its traceback. This module imports nothing, so that every
layer can raise it without depending on the command line.
"""


class UserError(Exception):
    """A mistake in the user's input: reported as one line, never as a traceback."""


__all__ = ["UserError"]
