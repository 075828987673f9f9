"""Exceptions of hybrid_bringup: one base, :class:`BringupError`, and a class per failure."""


class BringupError(Exception):
    """Base of every error of the bring-up, the demo and the bag tools."""


class BringupConfigError(BringupError):
    """The bring-up YAML file is unreadable or invalid; the message names the key."""


class ProcessStartError(BringupError):
    """A node's executable could not be found or started."""


class ProcessDiedError(BringupError):
    """A process of the stack exited while it should have been running."""


class StartupTimeoutError(BringupError):
    """A node did not come up (services, action server, lifecycle state) in time."""


class DemoError(BringupError):
    """A step of the demo failed (the message names the step)."""


class Interrupted(BringupError):
    """SIGINT or SIGTERM arrived: the stack is being stopped."""
