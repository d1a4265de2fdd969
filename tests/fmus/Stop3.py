"""FMI 3.0 (pythonfmu3): a model that asks to end the simulation. y integrates the input u, count counts the
steps; the step that reaches stop_at returns terminateSimulation (no early return: the step is completed)."""
from pythonfmu3 import Fmi3Causality as C, Fmi3Slave, Fmi3StepResult, Fmi3Variability as V, Float64, Int64


class Stop3(Fmi3Slave):
    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.time, self.u, self.y, self.count, self.stop_at = 0.0, 0.0, 0.0, 0, 0.7
        self.register_variable(Float64("time", causality=C.independent, variability=V.continuous))
        self.register_variable(Float64("u", causality=C.input, variability=V.continuous, start=0.0))
        self.register_variable(Float64("y", causality=C.output, variability=V.continuous))
        self.register_variable(Int64("count", causality=C.output, variability=V.discrete))
        self.register_variable(Float64("stop_at", causality=C.parameter, variability=V.fixed, start=0.7))

    def to_xml(self, model_options=dict()):   # no output depends directly on an input
        root = super().to_xml(model_options)
        for output in root.find("ModelStructure").findall("Output"):
            output.set("dependencies", "")
        return root

    def do_step(self, current_time, step_size):
        self.y += self.u * step_size
        self.count += 1
        return Fmi3StepResult(terminateSimulation=current_time + step_size >= self.stop_at - 1e-9 * step_size)
