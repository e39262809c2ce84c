"""The grader's exceptions (shared by the channel, the runner and the checks)."""

from __future__ import annotations


class BadInput(Exception):
    """The submission cannot be graded at all (exit code 2). One line."""


class CheckFailed(Exception):
    """A check failed: ``detail`` says what was measured, ``hint`` what to look at."""

    def __init__(self, detail: str, hint: str = "") -> None:
        super().__init__(detail)
        self.detail = detail
        self.hint = hint


class StudentError(CheckFailed):
    """The submitted code raised an exception (``exc_type``), or its process died."""

    def __init__(self, detail: str, hint: str = "", exc_type: str = "") -> None:
        super().__init__(detail, hint)
        self.exc_type = exc_type


class CheckTimeout(BaseException):
    """A time limit ran out (a BaseException: no ``except Exception`` swallows it)."""
