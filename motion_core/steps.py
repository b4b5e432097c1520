"""Step generators: work that yields its progress and returns its result."""


def run_steps(steps, progress=None):
    """Drain a step generator (calling ``progress(value)`` on each yield); -> its result."""
    while True:
        try:
            value = next(steps)
        except StopIteration as done:
            return done.value
        if progress is not None:
            progress(value)
