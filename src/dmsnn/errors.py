"""Exceptions raised by dmsnn, each naming the offending field or file."""


class DmsnnError(Exception):
    """Base class for all dmsnn errors."""


class ConfigError(DmsnnError, ValueError):
    """A configuration value is missing, of the wrong type or out of its allowed range."""


class ModelFileError(DmsnnError, OSError):
    """A saved model file is corrupt, truncated or of an incompatible format version."""


class SensorError(DmsnnError, ValueError):
    """A sensor reading (joint angles, task position, velocity) is NaN, infinite or malformed."""


class WorkspaceError(DmsnnError, ValueError):
    """A requested target lies outside the reachable workspace."""


class OutputPathError(DmsnnError, OSError):
    """An output path is a directory where a file is expected (or the reverse), or cannot be written."""
