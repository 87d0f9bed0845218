"""Errors a user can cause. The CLI prints their message and exits 2, without a traceback.

Every message says what was wrong and how to fix it.
"""


class PlanetNNError(Exception):
    """Base class of every user-caused error in planet_nn."""


class ConfigError(PlanetNNError):
    """A configuration file or override is malformed, unknown or out of range."""


class InputError(PlanetNNError):
    """An input (image, position, window, rig file) is of the wrong shape, range or place."""


class DataError(PlanetNNError):
    """A file on disk (shard, index, checkpoint, manifest) is corrupt, stale or foreign."""


class TrainingError(PlanetNNError):
    """Training cannot go on (the loss or gradient stayed non-finite); the message says what to change."""
