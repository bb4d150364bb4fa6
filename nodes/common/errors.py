"""Errors of the docking core (one base class for the package)."""


class DockingError(Exception):
    """Base class of every error raised by the docking core and its adapters."""


class ConfigError(DockingError, ValueError):
    """A configuration value is missing, of the wrong type or out of range.

    The message always starts with the dotted name of the field at fault.
    """
