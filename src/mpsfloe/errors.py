"""Errors a run reports to the user (the CLI turns them into one message and an exit status)."""


class RunError(RuntimeError):
    """The run cannot go on (instability, particles lost, solver failure, outputs not
    writable). The message names the step, the time, what failed and what to try."""


class RunInterrupted(Exception):
    """The run was stopped by a signal after writing a checkpoint."""

    def __init__(self, signum: int, message: str):
        super().__init__(message)
        self.signum = signum
