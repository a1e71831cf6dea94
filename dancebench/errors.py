"""The exception tree of dancebench.

Every error the suite raises on bad input derives from :class:`DancebenchError`,
names the offending file or value, says what was expected and, where one is
likely, the cause. Every class pickles with its message, so an error raised in a worker
process of the bench reaches the user as it was raised.

- :class:`DancebenchError` -- base class.
- :class:`InputError` -- a file or argument is missing, malformed or out of range.
- :class:`TakeError` -- a take directory is inconsistent (an :class:`InputError`).
- :class:`ModelError` -- a stored model is missing, tampered with or incompatible.
- :class:`OutputError` -- an output folder may not be written or replaced as asked.
- :class:`NotFittedError` -- an estimator was used before ``fit``.
- :class:`UnknownNameError` -- a registry lookup failed; the message lists the known names.
- :class:`WorkerError` -- a worker process of a parallel stage died (killed or crashed).
"""


class DancebenchError(Exception):
    """Base class of every error raised by dancebench (the world has its own tree)."""


class InputError(DancebenchError, ValueError):
    """A file or argument is missing, malformed or out of range."""


class TakeError(InputError):
    """A take directory is inconsistent with its own ``take.json``."""


class ModelError(InputError):
    """A stored model is missing, tampered with or from another body layout."""


class OutputError(InputError):
    """An output folder may not be written or replaced as asked (see docs/outputs.md)."""


class NotFittedError(DancebenchError, RuntimeError):
    """An estimator method that needs ``fit`` was called before it."""


class UnknownNameError(InputError, KeyError):
    """A name is not in a registry; the message lists the known names."""

    def __init__(self, kind, name, known):
        self.kind, self.name, self.known = kind, name, sorted(known)
        super().__init__(f"unknown {kind} {name!r}; known: {', '.join(self.known)}")

    def __reduce__(self):
        # Pickle rebuilds an exception from ``args`` (here the message alone), which does
        # not fit this __init__; a worker's error must reach the parent intact.
        return type(self), (self.kind, self.name, self.known)

    def __str__(self):
        return self.args[0]


class WorkerError(DancebenchError, RuntimeError):
    """A worker process died mid-unit: killed by the system (memory) or a native crash."""
