"""The plant wrapper's bookkeeping: the model built lazily from the parameters set so far, the command held,
one exchange step advanced."""
from ..plant import HydraulicActuator as Model


class PlantSlot:
    _model = None
    u = 0.0
    valve_stuck = False
    stepping = False   # set after exitInitializationMode: tunable parameters then retune the live model

    def model_arguments(self):
        """(args, kwargs) of the model for the current parameters."""
        raise NotImplementedError

    def invalid(self, error):
        """Report a bad parameter (ValueError) the wrapper's way; must raise."""
        raise error

    def _reset(self, name=None):
        """A parameter changed: before stepping, the model is built anew; while stepping (a tunable one),
        the live model keeps its state and takes the new value."""
        if not (self.stepping and self._model is not None):
            self._model = None
            return
        try:
            self._model.params.validate()
        except ValueError as e:
            self.invalid(e)
        self._model.retune()

    def _set_stuck(self, stuck):
        self.valve_stuck = bool(stuck)
        if self._model is not None:
            self._model.stuck = self.valve_stuck   # the model takes it in at once

    def _set_command(self, u):
        self.u = u
        if self._model is not None:
            self._model.set_command(u)

    def build_model(self):
        """The model of the current parameters and the command held, built if there is none."""
        if self._model is None:
            args, kwargs = self.model_arguments()
            try:
                self._model = Model(*args, **kwargs)
            except ValueError as e:
                self.invalid(e)
            self._model.set_command(self.u)
        return self._model

    def output_values(self):
        """The model's outputs (F, x, v, p_i, p_o, x_sp), the model built first if there is none."""
        return (self._model or self.build_model()).values

    def advance(self, current_time, step_size):
        """Advance the model over the step; a message if the state blew up, else None."""
        try:
            (self._model or self.build_model()).advance(step_size)
        except ArithmeticError as e:
            return f"t={current_time + step_size:g} s: {e} (u={self.u!r})"
        return None
