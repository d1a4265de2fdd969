class CosimError(Exception):
    """A co-simulation cannot start or could not finish; the message is one line for the user."""
