"""The commands of the ``missionctl`` CLI, one module per command or group.

Each command parses its options, calls the library and prints; :mod:`missionctl.cli` assembles
them into the typer app and turns a :class:`~missionctl.errors.MissionctlError` into a message
and exit code 1.
"""
