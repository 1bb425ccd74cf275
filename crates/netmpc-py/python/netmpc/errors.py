"""Exceptions of netmpc. Each carries the same file, field and reason as the CLI's message.

``str(e)`` is the CLI's one-line message; ``e.file`` the file (or ``"<python>"`` for a model
built in Python), ``e.field`` the TOML path of the offending field (``vertex[0].phi``,
``network.mati``) or ``None``, ``e.reason`` the reason alone, ``e.kind`` the class of the
mistake (for model files, the ``ModelErrorKind`` of docs/model-format.md).
"""


class NetmpcError(Exception):
    """Base class of every netmpc error."""

    def __init__(self, message, file=None, field=None, reason=None, kind=None):
        super().__init__(message)
        self.file = file
        self.field = field
        self.reason = reason if reason is not None else message
        self.kind = kind


class ModelError(NetmpcError, ValueError):
    """A model file (or a model built in Python) was rejected."""


class ScenarioError(NetmpcError, ValueError):
    """A scenario file or dict was rejected."""


class DesignError(NetmpcError):
    """The offline design failed (an infeasible step, or SDPs too large)."""


class DesignFileError(NetmpcError):
    """A design file was refused at load (unreadable, altered, failed checks)."""


class RunError(NetmpcError):
    """A simulation, campaign or comparison could not be set up."""
