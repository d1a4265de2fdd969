class CosimError(Exception):
    """A co-simulation cannot start or could not finish; the message is one line for the user (line breaks
    in it, e.g. from a name in a scenario file or an FMU's log, become spaces)."""

    def __init__(self, message=""):
        super().__init__(" ".join(str(message).split()))
