"""The wrist-rate controller with a method and tolerance that can be switched while it runs."""

import dataclasses

from pydrake.systems.framework import BasicVector

from wristdrake.control import config as params
from wristdrake.control import controller as ctl


class MethodSwitchController(ctl.WristRateController):
    """The wrist-rate controller with a method that can be switched while it runs.

    .. pydrake_system::

        name: MethodSwitchController
        input_ports:
        - commanded_twist
        - joint_positions
        output_ports:
        - joint_rates
        - mode
        - scale
        - status
        - fault
        - orientation_deviation

    Ports, state and update are those of
    :class:`wristdrake.control.controller.WristRateController` (the same
    :func:`wristdrake.control.resolved_rate.solve_step` every ``period``, offset 0); the
    method ("resolved_rate" or "coordinated") is a numeric parameter of the
    Context, set with :meth:`set_method`, so switching it takes effect at the
    next update without rebuilding the diagram. The method in force is an input
    of the step (:meth:`step_method`), so the update runs the compiled law when
    numba is installed, whichever method; so is ``singular_tolerance``
    (:meth:`set_tolerance`, rad; the config of :meth:`step_parameters`).

    Args:
        config: a :class:`wristdrake.control.controller.ControllerConfig`; its method and
            tolerance are the defaults.
    """

    def __init__(self, config):
        super().__init__(config)
        self._params = {
            (m, config.singular_tolerance): dataclasses.replace(config, method=m)
            for m in params.METHODS
        }
        self._method_param = self.DeclareNumericParameter(
            BasicVector([float(params.METHODS.index(config.method))])
        )
        self._tolerance_param = self.DeclareNumericParameter(
            BasicVector([config.singular_tolerance])
        )

    def get_method(self, context):
        """The method in force in this system's ``context``."""
        return params.METHODS[
            int(round(context.get_numeric_parameter(self._method_param).GetAtIndex(0)))
        ]

    def set_method(self, context, method):
        """Switch to ``method`` ("resolved_rate" or "coordinated") from the next update."""
        params.check_choice("method", method, params.METHODS)
        context.get_mutable_numeric_parameter(self._method_param).SetAtIndex(
            0, float(params.METHODS.index(method))
        )

    def get_tolerance(self, context):
        """The ``singular_tolerance`` (rad) in force in this system's ``context``."""
        return context.get_numeric_parameter(self._tolerance_param).GetAtIndex(0)

    def set_tolerance(self, context, tolerance):
        """Use ``singular_tolerance`` = ``tolerance`` (rad) from the next update (checked
        as :class:`~wristdrake.control.config.ControllerConfig` checks it). Lowered below the
        deviation in force, the hand closes on the path; set to 0, the exact path
        continues from where the hand is."""
        self._config_for(self.get_method(context), tolerance)
        context.get_mutable_numeric_parameter(self._tolerance_param).SetAtIndex(0, float(tolerance))

    def _config_for(self, method, tolerance):
        key = (method, float(tolerance))
        if key not in self._params:
            self._params[key] = dataclasses.replace(
                self.config, method=method, singular_tolerance=float(tolerance)
            )
        return self._params[key]

    def step_parameters(self, context):
        """The parameters of the tolerance in force (the method is the step's input)."""
        return self._config_for(self.config.method, self.get_tolerance(context))

    def step_method(self, context):
        """The method in force: an input of the step."""
        return self.get_method(context)
