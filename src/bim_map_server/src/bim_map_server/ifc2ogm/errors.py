"""The one error type for bad input: it names the file and the problem."""


class InputError(Exception):
    """A problem with the user's model or options, reported as one line without a traceback."""

    def __init__(self, path, problem):
        super().__init__(f"{path}: {problem}")
        self.path = str(path)
        self.problem = problem
