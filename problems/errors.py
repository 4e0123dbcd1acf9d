"""The one error type for bad user input: one clear line, exit status 2."""


class InputError(ValueError):
    """Bad input file, key or argument. ``str(err)`` is the whole message."""
