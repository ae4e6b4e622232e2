"""The one exception type for bad input: its message names the file or key and what to do."""


class DataError(ValueError):
    """Bad input data or configuration; entry points print the message and exit without a traceback."""
