"""The error a ``socialdqn`` subcommand raises for input it cannot use (a bad folder, file or field):
the command prints it as ``socialdqn <command>: error: ...`` and exits 2. Subcommands that other
packages add (``socialdqn referee``) raise subclasses of it."""

from __future__ import annotations


class CommandError(ValueError):
    """Input a subcommand cannot use; the message says which and why."""
