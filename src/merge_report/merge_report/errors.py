"""The one error the report's inputs raise: the command prints its message and exits with code 2."""


class ReportInputError(ValueError):
    """An input the report cannot be made from (missing, truncated or corrupt file, no world states, bad JSON); the
    message names the file and the problem."""
