"""The referee study's one error type: bad bags, folders, manifests or answers, with the reason."""

from __future__ import annotations

from socialdqn_common.errors import CommandError


class RefereeError(CommandError):
    """Input the referee study cannot use; the message says which file or field and why."""


class StudyError(RefereeError):
    """A study folder or answers file that does not follow docs/referee-study.md."""
