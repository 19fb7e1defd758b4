"""Errors a user can fix: bad demonstrations, files, scenarios.

Every message names what is wrong and where (file, field, index). The CLI
prints these without a traceback and exits non-zero; anything else is a bug.
"""


class ImitationError(ValueError):
    """Base class of every error caused by user input."""


class DemonstrationError(ImitationError):
    """A demonstration is malformed (shape, NaN, order, missing object)."""


class ModelFileError(ImitationError):
    """A saved file (demonstration, task model) is corrupt or of another
    format version."""


class ScenarioError(ImitationError):
    """A scenario file has an unknown field, a wrong type, or names a model
    or frame that does not exist."""


class CaptureError(ImitationError):
    """Capture from a video cannot proceed: a video that cannot be opened,
    a rig file with a bad field, a camera file of another image size, a
    marker never or only once seen; the message names the file, the frame
    and the marker."""


class SimulationError(ImitationError):
    """The simulation itself failed (for instance the contact solver did not
    converge); the message says when and why. Usually a scenario asks for
    something physically extreme (very stiff constraints, deep contact)."""


class PlanningError(ImitationError):
    """The global planner found no plan (start in collision, no path, or
    the time budget ran out): the task failed, which is not bad input."""


class Terminated(KeyboardInterrupt):
    """The process was asked to stop (SIGTERM).

    A `KeyboardInterrupt`, so every clean-up that runs for Ctrl+C (removing
    a temporary output folder, stopping a sweep's workers) runs for it too;
    the CLI exits with 143 instead of 130.
    """
