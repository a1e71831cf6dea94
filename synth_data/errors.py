"""The world's exception tree, apart from the system's (:mod:`dancebench.errors`).

The world shares no code with the system under test, errors included, so that nothing
the system gets wrong can be hidden by a shared definition.

- :class:`WorldError` -- base class of every error the world raises.
- :class:`InputError` -- an argument, option or file is missing, malformed or out of range.
- :class:`UnknownNameError` -- a registry lookup failed; the message lists the known names.
- :class:`RetargetError` -- a motion-capture clip would drive the body unfaithfully.
"""


class WorldError(Exception):
    """Base class of every error raised by synth_data."""


class InputError(WorldError, ValueError):
    """An argument, option or file is missing, malformed or out of range."""


class UnknownNameError(InputError, KeyError):
    """A name is not in a registry; the message lists the known names."""

    def __init__(self, kind, name, known):
        self.kind, self.name, self.known = kind, name, sorted(known)
        super().__init__(f"unknown {kind} {name!r}; known: {', '.join(self.known)}")

    def __reduce__(self):
        return type(self), (self.kind, self.name, self.known)

    def __str__(self):
        return self.args[0]


class RetargetError(InputError):
    """A motion-capture clip cannot drive the body faithfully (the check failed)."""
