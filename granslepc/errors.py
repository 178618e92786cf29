"""The exception of bad input, shared by the library's parameter checks and the command line's validation
layer (granslepc.ranges): an InputError is the caller's mistake (exit code 2), any other exception an internal
failure (exit code 1). It is a ValueError, so Python callers may catch either."""


class InputError(ValueError):
    """A parameter outside its valid range; the message names it and the range."""
