"""The one error type for bad user input: one clear line, exit status 2."""


class InputError(ValueError):
    """Bad input file, key or argument. ``str(err)`` is the whole message."""


def one_line(text: str) -> str:
    """``text`` with every non-printable character escaped (a key or a file name may hold a
    line break or a terminal control sequence)."""
    return "".join(c if c.isprintable() else c.encode("unicode_escape").decode("ascii") for c in text)
