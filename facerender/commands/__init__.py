"""Subcommands of the ``facerender`` command, one module per area; loaded lazily by ``facerender.cli``."""
