"""The world's one user-facing error.

The world imports nothing of the rest of the project, so it has an error type of its
own; ``mba`` (:mod:`sim.cli`) prints it as one line, ``mba: error: ...``, as it does
:class:`hdl.contract.errors.MbaError`.
"""

__all__ = ["WorldError"]


class WorldError(ValueError):
    """Bad input to the world: a bad scenario file, an unknown task or bump mode, a
    value out of range.

    The message says what is wrong, where, and what is allowed.
    """
