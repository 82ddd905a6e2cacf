"""User-facing errors. The CLI prints ``str(err)`` as one line and exits with code 2."""


class CgxError(Exception):
    """Bad input from the user (a file, key or value); the message names it."""
