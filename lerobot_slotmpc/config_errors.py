"""The error this package's policy configs raise for an invalid setting, so that LeRobot's command lines show it.

draccus, which builds configs for `lerobot-train` and `lerobot-eval`, replaces any ValueError or TypeError
raised while it instantiates a config with "Couldn't instantiate class ... using the given arguments", and
the reason is lost from the last lines a user sees. A draccus `ParsingError` keeps its message on every path
(`--policy.type`, `--policy.path`, a config file), so the configs raise `ConfigError`, one.
"""

from collections.abc import Iterator
from contextlib import contextmanager

from draccus.utils import ParsingError


class ConfigError(ParsingError):
    """An invalid policy setting; the message names the setting and what to choose instead."""


@contextmanager
def raised_as_config_errors() -> Iterator[None]:
    """Re-raises a ValueError of the validation inside (ours or LeRobot's) as a `ConfigError`."""
    try:
        yield
    except ValueError as error:
        raise ConfigError(str(error)) from None
