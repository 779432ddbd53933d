"""The ``torquelab`` command. Each ``cmd_<name>.py`` module here is one subcommand."""
