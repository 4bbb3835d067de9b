"""The referee study's one error type: bad bags, folders, manifests or answers, with the reason."""

from __future__ import annotations


class RefereeError(ValueError):
    """Input the referee study cannot use; the message says which file or field and why."""


class StudyError(RefereeError):
    """A study folder or answers file that does not follow docs/referee-study.md."""
