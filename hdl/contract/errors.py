"""The one error type that the command line turns into a single clear line."""


class MbaError(Exception):
    """A user-facing error: bad input, a bad file, an impossible configuration.

    The message says what is wrong, where, and what is allowed. The CLI prints it as
    one line (``mba: error: ...``) and exits with status 2, without a traceback.
    """
