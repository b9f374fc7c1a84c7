"""Exceptions that follow the life of a run: input, setup, run, parse."""


class GeodemError(Exception):
    """Base class of every error geodem raises on purpose."""


class SceneError(GeodemError, ValueError):
    """Bad input: names the offending key and what is wrong with it."""

    def __init__(self, key, problem):
        self.key = key
        self.problem = problem
        super().__init__(f"{key}: {problem}")


class EngineNotFound(GeodemError):
    """An engine's executable or library is not installed."""


class RunFailed(GeodemError):
    """An engine exited with an error."""

    def __init__(self, message, returncode=None, run_dir=None, log_tail=""):
        self.returncode = returncode
        self.run_dir = run_dir
        self.log_tail = log_tail
        text = message
        if returncode is not None:
            text += f" (exit code {returncode})"
        if run_dir is not None:
            text += f"; run directory: {run_dir}"
        if log_tail:
            text += "\n--- log tail ---\n" + log_tail
        super().__init__(text)


class UnstableRun(GeodemError):
    """The integration blew up; no result is returned."""

    def __init__(self, step, reason):
        self.step = step
        self.reason = reason
        super().__init__(f"unstable run at step {step}: {reason}")


class ParseError(GeodemError):
    """An engine's output is missing or truncated."""
