"""The one error type for bad user input: one clear line, exit status 2."""

import re

# every character that str.splitlines breaks a line at
_LINE_BREAKS = re.compile("[\n\r\x0b\x0c\x1c\x1d\x1e\x85\u2028\u2029]")


class InputError(ValueError):
    """Bad input file, key or argument. ``str(err)`` is the whole message."""


def one_line(text: str) -> str:
    """``text`` with its line breaks escaped (a key or a file name may hold one)."""
    return _LINE_BREAKS.sub(lambda m: repr(m.group())[1:-1], text)
