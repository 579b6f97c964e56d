"""Errors that the CLI turns into one line on stderr and exit code 2."""


class ExploreError(Exception):
    """Bad input from the user: an unknown plugin, an impossible size or count, a bad parameter."""


class PluginError(ExploreError):
    """A plugin raised while it was being loaded or run."""
