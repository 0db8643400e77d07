"""The controller alone in a diagram the user builds, with the user's own plant."""

import numpy as np
import pytest
from pydrake.math import RigidTransform
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, Integrator, LogVectorOutput

from wristdrake.analysis import metrics as analysis
from wristdrake.arms import kinematics
from wristdrake.arms import model as arm
from wristdrake.control.controller import ControllerConfig
from wristdrake.simulation.runner import add_wrist_controller


def build(twist, q0, *, period=1 / 32):
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, time_step=0.0)
    # The user's plant: the arm on a pedestal 0.5 m up, turned 30 deg about Z.
    X_WB = RigidTransform([0.3, -0.2, 0.5])
    handles = arm.add_arm(plant, X_WB=X_WB)
    plant.Finalize()
    source = builder.AddSystem(ConstantVectorSource(twist))
    integrator = builder.AddSystem(Integrator(6))  # continuous: holds the rates exactly
    lower, upper, rates = arm.joint_limits(plant, handles)
    config = ControllerConfig(
        method="coordinated",
        period=period,
        integrator="euler",
        position_lower=tuple(lower),
        position_upper=tuple(upper),
        rate_limits=tuple(rates),
    )
    controller = add_wrist_controller(
        builder,
        plant,
        handles,
        config=config,
        twist_source=source.get_output_port(),
        positions_source=integrator.get_output_port(),
    )
    builder.Connect(controller.GetOutputPort("joint_rates"), integrator.get_input_port())
    q_log = LogVectorOutput(integrator.get_output_port(), builder, period)
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    integrator.set_integral_value(integrator.GetMyMutableContextFromRoot(context), q0)
    return diagram, context, q_log


def test_constant_command_in_a_user_diagram():
    # A combined twist at a regular pose: the hand must follow the exactly integrated
    # command (the analysis module's ideal motion) up to the zero-order-hold error of a
    # 1/32 s controller (the plain-function loop of the same set-up gives 2e-3 rad).
    q0 = np.radians([10, 20, 60, 15, 40, -20])
    twist = np.array([0.1, 0.2, 0.15, 0.02, 0.0, -0.01])  # theta5 moves away from 0
    diagram, context, q_log = build(twist, q0)
    simulator = Simulator(diagram, context)
    simulator.AdvanceTo(2.0)
    q_end = q_log.FindLog(simulator.get_context()).data()[:, -1]
    t_end = q_log.FindLog(simulator.get_context()).sample_times()[-1]
    ideal = analysis.IdealMotion([(0.0, twist)], q0)
    R_ideal, p_ideal = ideal.pose(t_end)
    angle = kinematics.rotation_angle(kinematics.hand_rotation(q_end)[None], R_ideal[None])[0]
    assert angle < 5e-3  # rad
    np.testing.assert_allclose(kinematics.wrist_centre_position(q_end), p_ideal, atol=1e-3)
    # ... and it did move: 2 s at |w| = 0.27 rad/s is half a radian.
    assert (
        kinematics.rotation_angle(
            kinematics.hand_rotation(q0)[None], kinematics.hand_rotation(q_end)[None]
        )[0]
        > 0.4
    )


def test_wrong_port_size_is_named():
    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlantSceneGraph(builder, time_step=0.0)
    handles = arm.add_arm(plant)
    plant.Finalize()
    source = builder.AddSystem(ConstantVectorSource(np.zeros(3)))
    with pytest.raises(ValueError, match="twist_source must be a port of size 6, got size 3"):
        add_wrist_controller(
            builder,
            plant,
            handles,
            config=ControllerConfig(),
            twist_source=source.get_output_port(),
        )


def test_default_positions_come_from_the_plant_state():
    # Without positions_source the controller reads the arm's joints out of the plant's
    # state, even when the plant holds more than the arm (a second arm here).
    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlantSceneGraph(builder, time_step=0.0)
    arm.add_arm(plant, model_name="left", X_WB=RigidTransform([0, 1, 0]))
    handles = arm.add_arm(plant, model_name="right")
    plant.Finalize()
    source = builder.AddSystem(ConstantVectorSource([0.0, 0.0, 0.2, 0, 0, 0]))
    controller = add_wrist_controller(
        builder, plant, handles, config=ControllerConfig(), twist_source=source.get_output_port()
    )
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    plant_context = plant.GetMyMutableContextFromRoot(context)
    q = np.radians([0, 10, 20, 0, 30, 0])
    for joint, value in zip(handles.joints, q):
        joint.set_angle(plant_context, value)
    ctrl_context = controller.GetMyContextFromRoot(context)
    np.testing.assert_allclose(controller.GetInputPort("joint_positions").Eval(ctrl_context), q)


@pytest.mark.parametrize(
    "model", ["package://wristdrake/arm.sdf", "package://wristdrake/kuka_kr6r900sixx.urdf"]
)
def test_a_replaced_config_takes_the_models_limits(model):
    # A config copied with dataclasses.replace() still has the model's limits, so
    # add_wrist_controller uses the plant's (not the paper arm's defaults as if given,
    # which it would refuse as beyond the model's).
    import dataclasses

    from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
    from pydrake.systems.framework import DiagramBuilder

    from wristdrake.arms import model as arm
    from wristdrake.control.config import ControllerConfig
    from wristdrake.simulation.runner import add_wrist_controller

    b = DiagramBuilder()
    plant, _ = AddMultibodyPlantSceneGraph(b, time_step=0.0)
    handles = arm.add_arm(plant, url=model)
    plant.Finalize()
    config = dataclasses.replace(ControllerConfig(), method="resolved_rate")
    controller = add_wrist_controller(b, plant, handles, config=config)
    lower = plant.GetPositionLowerLimits()
    assert controller.config.method == "resolved_rate"
    np.testing.assert_array_equal(controller.config.position_lower, lower)
