def did_you_mean(name, choices, prefix=""):
    """'; did you mean PREFIX+choice?' for the choice closest to a misspelt `name` (difflib), else ''."""
    import difflib
    close = difflib.get_close_matches(str(name), [str(c) for c in choices], n=1, cutoff=0.6)
    return f"; did you mean {prefix}{close[0]}?" if close else ""


class CosimError(Exception):
    """A co-simulation cannot start or could not finish; the message is one line for the user (line breaks
    in it, e.g. from a name in a scenario file or an FMU's log, become spaces)."""

    def __init__(self, message=""):
        super().__init__(" ".join(str(message).split()))


class Terminated(Exception):
    """An FMU asked to end the simulation (FMI 2.0: fmi2Discard from doStep with fmi2Terminated true; FMI 3.0:
    terminateSimulation from fmi3DoStep): not a failure, the run ends normally at `time` [s]."""

    def __init__(self, instance, time):
        super().__init__(f"{instance} asked to end the simulation at t = {time:.6g} s")
        self.instance, self.time = instance, time
