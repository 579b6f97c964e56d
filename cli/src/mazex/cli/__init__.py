"""The ``explore`` command line."""
