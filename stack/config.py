"""Configuration of the vehicle stack (``stack/stack.yaml``), validated by pydantic; every value's source
is given in the file's comments.

>>> load_stack_config().control_rate_hz
10.0
"""

from __future__ import annotations

from pathlib import Path

from pydantic import Field

from iauv.stack.docking import DockedConfig
from iauv.stack.navigation import DockedNavigationConfig
from iauv.vehicles.layout import Positive, Strict
from iauv.yamlsrc import config_loader

STACK_CONFIG_PATH = Path(__file__).parent / "stack.yaml"


class StackConfig(Strict):
    control_rate_hz: Positive = Field(description="Rate of the cascade controller (Hz).")
    arm_request_expiry_s: Positive = Field(description="Joint-velocity requests expire after this (s).")
    servo_max_jump_rad: Positive = Field(description="Visual-servo outlier gate on the joints (rad).")
    arm_control_rate_hz: Positive = Field(description="Rate of the arm's tool and joint control (Hz).")
    arm_joint_gain_per_s: Positive = Field(description="Joint-space moves: qdot = gain * error (1/s).")
    arm_joint_tolerance_rad: Positive = Field(description="Joint-space moves end within this (rad).")
    limit_stall_tolerance_rad: Positive = Field(description="Hall change under which a joint is still (rad).")
    limit_stall_s: Positive = Field(description="A driven joint still for this long is at a limit (s).")
    docked: DockedConfig
    docked_navigation: DockedNavigationConfig


load_stack_config = config_loader(StackConfig, STACK_CONFIG_PATH)
