"""The application layer: each ``dancebench`` subcommand chains the stages it needs.

One module per group of commands (:mod:`~dancebench.commands.world`,
:mod:`~dancebench.commands.capture`, :mod:`~dancebench.commands.audio`,
:mod:`~dancebench.commands.motion`, :mod:`~dancebench.commands.bench`), each a ``cmd_*``
function of the parsed arguments; :mod:`dancebench.cli` builds the parser and imports a
command's module only when it runs.
"""
