"""What the report's sections share: number formatting, markdown tables, the runner of shipped scenarios'
sweeps (each once, into BUILD/report/NAME), and a scenario's controller parameters."""
from pathlib import Path

from .. import api, store, sweep
from ..controller import ControllerParameters

LAWS = {1: "constant", 2: "constant plus proportional", 3: "power"}
SHORT = {"reaching_time_s": "T_r [s]", "band_time_s": "5 % band [s]", "rise_time_s": "rise [s]",
         "overshoot_pct": "overshoot [%]", "steady_state_error_N": "e_ss [N]", "chattering_rms_N": "chatter [N]",
         "chattering_freq_Hz": "chatter [Hz]", "control_activity": "activity [1/s]"}


def fmt(v):
    if v is None:
        return "never"
    if isinstance(v, str):
        return v
    return f"{v:.3g}" if abs(v) < 1e4 else f"{v:.2e}"


def table(headers, rows):
    lines = ["| " + " | ".join(headers) + " |", "|" + "---|" * len(headers)]
    lines += ["| " + " | ".join(fmt(c) for c in r) + " |" for r in rows]
    return "\n".join(lines)


def controller_of(scenario, point=None):
    """ControllerParameters of a scenario's controller with the controller.* values of a sweep point (or a
    table row) applied."""
    values = {**scenario.parameters, **(point or {})}
    return ControllerParameters(**{k.split(".", 1)[1]: v for k, v in values.items() if k.startswith("controller.")})


def step_size(scenario):
    spec = scenario.signals["controller.F_d"]
    return abs(spec["final"] - spec["initial"])


class Runner:
    """Runs shipped scenarios' sweeps into BUILD/report/NAME, once each."""

    def __init__(self, build_dir, workers, progress, say):
        self.build_dir, self.workers, self.progress, self.say = build_dir, workers, progress, say
        self.done = {}
        self._read = {}   # (scenario, run's file) -> its Results: several sections read the same runs

    def __call__(self, name):
        if name not in self.done:
            sc = api.load_scenario(name)
            self.say(f"{name}: {sc.description}")
            out = Path(self.build_dir) / "report" / name
            rows, path = sweep.run(sc, out_dir=out, workers=self.workers, build_dir=self.build_dir,
                                   progress=self.progress, keep=store.Keep(store.ALL))
            self.done[name] = (sc, rows, path)
        return self.done[name]

    def results(self, name, row):
        key = (name, row["file"])
        if key not in self._read:
            self._read[key] = store.read_results(self.done[name][2].parent / row["file"])
        return self._read[key]

