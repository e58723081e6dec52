"""Which stage of the check failed, so a valid scene never exits 2.

An ``InputError`` (exit 2) is the user's input, but only while it is read and validated:
the same class raised inside the pipeline (an ``Iop`` refused from within a robust fit, a
DLT on a degenerate subset of the matches) is about the run, not the scene. ``stage``
turns anything a stage raises into ``StageFailed``, which the loop reports as a failed
check (exit 1, the report kept, the traceback in failure.txt).
"""

from contextlib import contextmanager

from ..errors import SetupError

# What the command maps to exit 3: a broken environment stays one, whichever stage found it.
ENVIRONMENT = (SetupError, OSError, ModuleNotFoundError)


class StageFailed(Exception):
    """``exc`` was raised inside the stage ``stage``."""

    def __init__(self, stage, exc):
        super().__init__(stage, exc)
        self.stage, self.exc = stage, exc

    def __str__(self):
        return f"the {self.stage} stage failed: {type(self.exc).__name__}: {self.exc}"


@contextmanager
def stage(name):
    """Run the block as the stage ``name``. Stages nest; the innermost name is kept, since
    it says most about what failed."""
    try:
        yield
    except (StageFailed, *ENVIRONMENT):
        raise
    except Exception as exc:
        raise StageFailed(name, exc) from exc
