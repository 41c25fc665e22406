"""Progress and warning lines on stderr, throttled so that big models do not flood the terminal."""
import sys
import time


class Progress:
    """Prints `[ifc2ogm] ...` lines; `quiet` silences progress but never warnings."""

    def __init__(self, quiet=False, stream=None, interval_s=1.0):
        self.quiet = quiet
        self.stream = stream if stream is not None else sys.stderr
        self.interval_s = interval_s
        self._last_count_time = 0.0

    def info(self, message):
        if not self.quiet:
            print(f"[ifc2ogm] {message}", file=self.stream, flush=True)

    def warn(self, message):
        print(f"[ifc2ogm] warning: {message}", file=self.stream, flush=True)

    def count(self, label, done, total):
        """Reports `label done/total`, at most once per interval and always for the last item."""
        now = time.monotonic()
        if done == total or now - self._last_count_time >= self.interval_s:
            self._last_count_time = now
            self.info(f"{label} {done}/{total} elements")
