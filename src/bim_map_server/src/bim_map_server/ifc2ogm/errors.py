"""The one error type for bad input: it names the file and the problem."""
import os


def printable_path(path):
    """The path as UTF-8 text, bytes that are not UTF-8 shown as \\xNN (a message must print anywhere)."""
    return os.fsencode(str(path)).decode("utf-8", "backslashreplace")


class InputError(Exception):
    """A problem with the user's model or options, reported as one line without a traceback."""

    def __init__(self, path, problem):
        super().__init__(f"{printable_path(path)}: {problem}")
        self.path = str(path)
        self.problem = problem
