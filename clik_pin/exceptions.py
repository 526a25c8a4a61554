"""Exception hierarchy of clik_pin."""


class ClikError(Exception):
    """Base class of every error raised by clik_pin."""


class InvalidArgument(ClikError, ValueError):
    """An argument has a wrong shape, type or value.

    The message names the argument, what was expected and what was given.
    """
