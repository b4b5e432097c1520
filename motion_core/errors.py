"""The core's one error for input that cannot be continued."""


class ContinuationError(ValueError):
    """Input that cannot be continued; the message says what to do. Nothing was changed."""
