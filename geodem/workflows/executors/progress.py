"""A study's progress, the same whichever executor runs it: one line per finished run with
the count done and the time left (a tqdm bar instead on a terminal); retries and other
notices on stderr, also when the study is quiet."""
import sys
import time


def _duration(seconds):
    if seconds < 90:
        return f"{seconds:.0f} s"
    if seconds < 5400:
        return f"{seconds / 60:.1f} min"
    return f"{seconds / 3600:.1f} h"


class Progress:
    """Count the runs of a study as they finish.

    Parameters
    ----------
    total : int
        Runs to do.
    label : str
        Put before each line (``""``, ``"packing "``).
    quiet : bool
        No progress at all (notices are still said).
    stream : file, optional
        Where the progress goes (stdout); a terminal gets a bar.
    """

    def __init__(self, total, label="", quiet=False, stream=None):
        self.total, self.label, self.quiet = int(total), label, quiet
        self.stream = sys.stdout if stream is None else stream
        self.count = 0
        self.t0 = time.monotonic()
        self.bar = None
        if not quiet and total and getattr(self.stream, "isatty", lambda: False)():
            from tqdm import tqdm
            self.bar = tqdm(total=self.total, unit="run", desc=label.strip() or "runs",
                            file=self.stream)

    def left(self):
        """Estimated seconds left: the time per finished run so far times the runs left
        (the runs in parallel are in the rate), None before the first."""
        if not self.count:
            return None
        return (time.monotonic() - self.t0) / self.count * (self.total - self.count)

    def done(self, run):
        """One run finished (a :class:`~geodem.workflows.executors.records.Finished`)."""
        self.count += 1
        if self.quiet:
            return
        line = f"  [{self.count}/{self.total}] {self.label}{run.name}: {run.status}" + (
            "" if run.wall is None else f" ({run.wall:.1f} s)")
        if self.bar is not None:
            self.bar.set_postfix_str(f"{run.name}: {run.status}"[:60])
            self.bar.update(1)
            if run.failed or run.retries:
                self.bar.write(line, file=self.stream)
            if self.count >= self.total:
                self.bar.close()
            return
        left = self.left()
        if self.count < self.total and left is not None:
            line += f"; about {_duration(left)} left"
        print(line, file=self.stream, flush=True)

    def note(self, text):
        """A notice that must be seen (a retry and why): on stderr, above the bar."""
        if self.bar is not None:
            self.bar.write(text, file=sys.stderr)
        else:
            print(text, file=sys.stderr, flush=True)

    def close(self):
        if self.bar is not None:
            self.bar.close()
