"""The ``teleop-study`` command line: one module per sub-command."""
