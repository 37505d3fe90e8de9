"""The exceptions frictionlab raises.

Every error of the library arrives as a subclass of :class:`Error`, with the
message the command line prints (the file, line, column or setting at
fault and what was expected). Each also derives from the built-in exception
a Python user would look for (``OSError`` for a file that cannot be read,
``ValueError`` for a bad setting), so ``except ValueError`` works too.
Ctrl-C during a long call raises ``KeyboardInterrupt``.

>>> import frictionlab
>>> try:
...     frictionlab.read("no-such-file.lvm")
... except frictionlab.ReadError as e:
...     print("cannot read:", e)  # doctest: +ELLIPSIS
cannot read: no-such-file.lvm...
"""


class Error(Exception):
    """Any error of frictionlab."""


class ReadError(Error, OSError):
    """A recording, table or file that cannot be read or written."""


class RigError(Error, ValueError):
    """A rig file that is not valid (names the file and key)."""


class SettingError(Error, ValueError):
    """A setting or parameter outside what it accepts."""


class DesignError(Error, ValueError):
    """A filter specification that cannot be designed."""


class SimulationError(Error, RuntimeError):
    """A simulation that failed (tolerance, blow-up, budget)."""


class IdentifyError(Error, RuntimeError):
    """Identification that the data cannot support."""


class ModelFileError(Error, ValueError):
    """A model file that is not valid."""


class CompareError(Error, RuntimeError):
    """A comparison or report that cannot be made."""


class AnalysisError(Error, RuntimeError):
    """A Poincaré section, sweep or spectrum that cannot be computed."""


__all__ = [
    "Error",
    "ReadError",
    "RigError",
    "SettingError",
    "DesignError",
    "SimulationError",
    "IdentifyError",
    "ModelFileError",
    "CompareError",
    "AnalysisError",
]
