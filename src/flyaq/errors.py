"""Errors that the command line reports as one clean line with exit status 2."""

__all__ = ["FlyaqError", "ModelError", "ValidationFailed"]


class FlyaqError(Exception):
    """A problem with the user's input: reported as one line, exit status 2, nothing written."""

    exit_code = 2


class ModelError(FlyaqError):
    """A model file that cannot be read: malformed XML, unknown metamodel, dangling reference, unsafe XML."""


class ValidationFailed(FlyaqError):
    """A mission that loads but breaks one or more rules; ``problems`` holds one line per problem."""

    def __init__(self, problems):
        self.problems = list(problems)
        super().__init__(f"{len(self.problems)} problem(s) in the mission")
