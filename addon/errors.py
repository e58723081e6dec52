"""The three ways a dltlab run ends badly, each with its exit code (``cli``).

* ``InputError`` (core's, a ValueError), exit 2: the user's input is wrong; the message
  names the field or file and what was received.
* ``SetupError``, exit 3: the environment lacks something the run needs (a module, the
  Cycles OSL compiler, a worker process, a reachable scheduler); the message names what
  is missing and how to get it.
* A valid run whose check fails is not an exception: the report says ``pass: false`` and
  the command exits 1.
"""

from .core.errors import DegenerateError, InputError, ReflectionError

EXIT_OK, EXIT_FAIL, EXIT_BAD_INPUT, EXIT_SETUP = 0, 1, 2, 3


class SetupError(RuntimeError):
    """The environment or a run's machinery failed; not the user's input."""


__all__ = ["DegenerateError", "InputError", "ReflectionError", "SetupError",
           "EXIT_OK", "EXIT_FAIL", "EXIT_BAD_INPUT", "EXIT_SETUP"]
